"""Loop drift without ground truth: for sequences that end where they began.

The last scan is registered to the first (small_gicp's GICP); the drift is the difference
between that end-to-start pose and the odometry's own (the paper's real-world test). That
only means something for a loop: ``loop_overlap`` measures how much of the last scan's
structure (the points 0.5 m above the ground) lies on the first's once registered.
"""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import small_gicp

from lidartune_ros.data.pointcloud import xyz
from lidartune_ros.data.trajectory import Trajectory, rotation_angle
from lidartune_ros.errors import MetricError, SequenceError
from lidartune_ros.metrics.result import MetricResult, Reference


def register(source: np.ndarray, target: np.ndarray, initial_guess: np.ndarray) -> np.ndarray:
    """Pose of ``source`` (N x 3) in the frame of ``target``, coarse to fine GICP."""
    pose = np.asarray(initial_guess, dtype=np.float64)
    for resolution, max_distance in ((0.5, 5.0), (0.25, 1.0)):
        result = small_gicp.align(target, source, init_T_target_source=pose,
                                  registration_type='GICP',
                                  downsampling_resolution=resolution,
                                  max_correspondence_distance=max_distance, num_threads=1)
        if not result.converged:
            raise MetricError('drift: registering the last scan to the first did not converge')
        pose = result.T_target_source
    return pose


def _structure(points: np.ndarray, resolution: float = 0.25) -> np.ndarray:
    """Points 0.5 m above the ground (the scan's 5th z percentile), voxel-downsampled.

    The ground is left out because any two patches of flat ground overlap.
    """
    above = points[points[:, 2] > np.percentile(points[:, 2], 5) + 0.5]
    return np.asarray(small_gicp.voxelgrid_sampling(above, resolution).points())[:, :3]


def loop_overlap(first_scan: np.ndarray, last_scan: np.ndarray, within_m: float = 0.3) -> float:
    """Fraction of the last scan's structure within ``within_m`` of the first's, registered.

    Measured on simulated VLP-16 / HDL-64 drives: 0.59-0.87 for scans up to 4 m apart,
    0-0.24 from 12 m on (urban, forest, highway); 0 when registration fails. A
    self-similar scene (a corridor) overlaps wherever the scans are.
    """
    if len(first_scan) < 100 or len(last_scan) < 100:
        return 0.0
    try:
        pose = register(last_scan, first_scan, np.eye(4))
    except MetricError:
        return 0.0
    source, target = _structure(last_scan), _structure(first_scan)
    if not len(source) or not len(target):
        return 0.0
    from scipy.spatial import cKDTree  # 0.5 s to import: only where drift is scored
    distance, _ = cKDTree(target).query(source @ pose[:3, :3].T + pose[:3, 3])
    return float(np.mean(distance < within_m))


def loop_drift(first_scan: np.ndarray, last_scan: np.ndarray, est: Trajectory) -> MetricResult:
    """Drift of ``est`` over a closed loop: trans [m] + rot [rad] (the paper's objective)."""
    est.check('estimate')
    if len(first_scan) < 100 or len(last_scan) < 100:
        raise MetricError('drift: first and last scans need at least 100 points')
    estimated = np.linalg.inv(est.poses[0]) @ est.poses[-1]
    measured = register(last_scan, first_scan, np.eye(4))
    error = np.linalg.inv(estimated) @ measured
    trans = float(np.linalg.norm(error[:3, 3]))
    rot = float(rotation_angle(error[:3, :3]))
    return MetricResult('drift', trans + rot, 'm+rad', len(est), 0, 0, 0,
                        {'trans_m': trans, 'rot_deg': float(np.degrees(rot)),
                         'loop_gap_m': float(np.linalg.norm(measured[:3, 3]))})


@dataclass(frozen=True)
class Drift:
    """``drift``: the loop's end-to-start error, no ground truth needed (it checks the loop
    with one where there is)."""

    name: ClassVar[str] = 'drift'
    unit: ClassVar[str] = 'm+rad'
    needs_ground_truth: ClassVar[bool] = False
    loop_min_overlap: float = 0.5
    loop_max_gap_m: float = 5.0

    def check(self, ref: Reference) -> None:
        """Raise SequenceError unless ``ref`` ends where it began."""
        hint = 'the drift metric needs sequences that end where they began'
        if ref.gt is not None:
            gap = float(np.linalg.norm(ref.gt.positions[-1] - ref.gt.positions[0]))
            if gap > self.loop_max_gap_m:
                raise SequenceError(f'{ref.name}: not a loop: its ground truth ends {gap:.1f} m '
                                    f'from its start (objective.loop_max_gap_m = '
                                    f'{self.loop_max_gap_m:g}); {hint}')
        overlap = loop_overlap(*self._scans(ref))
        if overlap < self.loop_min_overlap:
            raise SequenceError(f'{ref.name}: not a loop: its last scan overlaps its first by '
                                f'{overlap:.0%} (objective.loop_min_overlap = '
                                f'{self.loop_min_overlap:g}); {hint}')

    def score(self, ref: Reference, est: Trajectory) -> MetricResult:
        return loop_drift(*self._scans(ref), est)

    @staticmethod
    def _scans(ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        if not ref.clouds:
            raise MetricError(f'drift: {ref.name or "the sequence"} has no first and last scan')
        return xyz(ref.clouds[0]), xyz(ref.clouds[-1])
