"""Trajectories (int nanosecond stamps + 4x4 poses), path length and rotation angle,
association, and TUM/KITTI files.

The files are read and written here, not by evo's ``file_interface``: it names neither the file
nor the line of a bad row, fails with UnicodeDecodeError on a binary file, writes stamps as
float64 (nanoseconds lost: they would no longer match the bag's) and not atomically.
scipy and evo are imported where they are used: they take 0.75 s to import, which a command
that stops on an error need not pay.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lidartune_ros.atomic import atomic_open
from lidartune_ros.errors import MetricError


def not_increasing_at(stamps_ns: np.ndarray) -> int | None:
    """Index of the first stamp not after the one before it; None when strictly increasing."""
    steps = np.diff(stamps_ns) <= 0
    return int(np.argmax(steps)) + 1 if steps.any() else None


@dataclass(frozen=True)
class Trajectory:
    """Poses ``poses[i]`` (4x4, world <- sensor) at ``stamps_ns[i]`` (int ns, increasing)."""

    stamps_ns: np.ndarray
    poses: np.ndarray

    def __post_init__(self) -> None:
        stamps = np.asarray(self.stamps_ns, dtype=np.int64)
        poses = np.asarray(self.poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(poses) != len(stamps):
            raise MetricError(f'trajectory needs N stamps and N 4x4 poses, '
                              f'got {stamps.shape} and {poses.shape}')
        object.__setattr__(self, 'stamps_ns', stamps)
        object.__setattr__(self, 'poses', poses)

    def __len__(self) -> int:
        return len(self.stamps_ns)

    @property
    def positions(self) -> np.ndarray:
        return self.poses[:, :3, 3]

    def check(self, what: str = 'trajectory') -> 'Trajectory':
        """Raise MetricError unless non-empty, strictly increasing and finite."""
        if len(self) == 0:
            raise MetricError(f'{what} is empty')
        bad = not_increasing_at(self.stamps_ns)
        if bad is not None:
            raise MetricError(f'{what} stamps are not increasing at pose {bad}')
        if not np.isfinite(self.poses).all():
            bad = int(np.argmax(~np.isfinite(self.poses).reshape(len(self), -1).all(axis=1)))
            raise MetricError(f'{what} has a non-finite pose at index {bad}')
        return self

    def relative_to_first(self) -> 'Trajectory':
        """The same motion expressed in the frame of the first pose."""
        return Trajectory(self.stamps_ns, np.linalg.inv(self.poses[0]) @ self.poses)

    def interpolate(self, stamps_ns: np.ndarray) -> 'Trajectory':
        """Poses at ``stamps_ns``: lerp + slerp inside, constant velocity outside the span."""
        from scipy.spatial.transform import Rotation, Slerp
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        if len(self) == 1:
            return Trajectory(stamps_ns, np.repeat(self.poses[:1], len(stamps_ns), axis=0))
        t = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64)
        q = (stamps_ns - self.stamps_ns[0]).astype(np.float64)
        out = np.tile(np.eye(4), (len(q), 1, 1))
        inside = np.clip(q, t[0], t[-1])
        out[:, :3, :3] = Slerp(t, Rotation.from_matrix(self.poses[:, :3, :3]))(inside).as_matrix()
        for axis in range(3):
            out[:, axis, 3] = np.interp(inside, t, self.poses[:, axis, 3])
        for ends, (a, b) in ((q < t[0], (0, 1)), (q > t[-1], (-2, -1))):
            if ends.any():  # extrapolate the first / last step's motion
                step = np.linalg.inv(self.poses[a]) @ self.poses[b]
                rotvec = Rotation.from_matrix(step[:3, :3]).as_rotvec()
                frac = (q[ends] - inside[ends]) / (t[b] - t[a])
                delta = np.tile(np.eye(4), (len(frac), 1, 1))
                delta[:, :3, :3] = Rotation.from_rotvec(frac[:, None] * rotvec).as_matrix()
                delta[:, :3, 3] = frac[:, None] * step[:3, 3]
                out[ends] = out[ends] @ delta
        return Trajectory(stamps_ns, out)


def path_distances(poses: np.ndarray) -> np.ndarray:
    """Cumulative path length at each pose (devkit ``trajectoryDistances``)."""
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def rotation_angle(rot: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] of (..., 3, 3) matrices, as the devkit computes it."""
    d = 0.5 * (np.trace(rot, axis1=-2, axis2=-1) - 1.0)
    return np.arccos(np.clip(d, -1.0, 1.0))


@dataclass(frozen=True)
class Association:
    """Index pairs of matched poses, plus what could not be matched."""

    ref_index: np.ndarray
    est_index: np.ndarray
    n_missing: int     # reference poses with no estimate
    n_unmatched: int   # estimates with no reference pose


def associate(ref: Trajectory, est: Trajectory, max_diff_ns: int = 1_000_000) -> Association:
    """Match reference and estimated poses by stamp (evo's sync) within ``max_diff_ns``."""
    from evo.core import sync
    if len(est) == 0 or len(ref) == 0:
        return Association(np.zeros(0, int), np.zeros(0, int), len(ref), len(est))
    t0 = min(ref.stamps_ns[0], est.stamps_ns[0])
    ref_i, est_i = sync.matching_time_indices((ref.stamps_ns - t0) * 1e-9,
                                              (est.stamps_ns - t0) * 1e-9,
                                              max_diff=max_diff_ns * 1e-9)
    ref_i, est_i = np.asarray(ref_i, dtype=int), np.asarray(est_i, dtype=int)
    return Association(ref_i, est_i, len(ref) - len(ref_i), len(est) - len(est_i))


def matched_poses(gt: Trajectory, est: Trajectory, max_diff_ns: int,
                  ) -> tuple[Trajectory, Trajectory, Association]:
    """The poses of ``gt`` and ``est`` that match by stamp, and the association."""
    gt.check('ground truth')
    est.check('estimate')
    assoc = associate(gt, est, max_diff_ns)
    if len(assoc.ref_index) < 2:
        raise MetricError(f'only {len(assoc.ref_index)} estimated poses match the ground truth '
                          f'within {max_diff_ns * 1e-6:g} ms')
    return (Trajectory(gt.stamps_ns[assoc.ref_index], gt.poses[assoc.ref_index]),
            Trajectory(est.stamps_ns[assoc.est_index], est.poses[assoc.est_index]), assoc)


def read_tum(path: Path | str) -> Trajectory:
    """Read ``stamp_s x y z qx qy qz qw`` lines."""
    from scipy.spatial.transform import Rotation
    data = _load_rows(path, 8)
    poses = np.tile(np.eye(4), (len(data), 1, 1))
    poses[:, :3, :3] = Rotation.from_quat(data[:, 4:8]).as_matrix()
    poses[:, :3, 3] = data[:, 1:4]
    stamps = np.round(data[:, 0] * 1e9).astype(np.int64)
    return Trajectory(stamps, poses)


def write_tum(path: Path | str, traj: Trajectory) -> None:
    """Write a TUM file (stamps in seconds, nanosecond precision)."""
    from scipy.spatial.transform import Rotation
    quat = Rotation.from_matrix(traj.poses[:, :3, :3]).as_quat()
    with atomic_open(path) as out:
        for stamp, pos, q in zip(traj.stamps_ns, traj.positions, quat):
            sec, nsec = divmod(int(stamp), 1_000_000_000)
            out.write(f'{sec}.{nsec:09d} ' + ' '.join(f'{v:.9g}' for v in (*pos, *q)) + '\n')


def read_kitti(path: Path | str, times: Path | str | None = None,
               period_ns: int = 100_000_000) -> Trajectory:
    """Read KITTI poses (12 numbers a line), stamped by a times file or at ``period_ns``."""
    data = _load_rows(path, 12)
    poses = np.tile(np.eye(4), (len(data), 1, 1))
    poses[:, :3, :] = data.reshape(-1, 3, 4)
    if times is None:
        stamps = np.arange(len(data), dtype=np.int64) * period_ns
    else:
        stamps = np.round(_load_rows(times, 1)[:, 0] * 1e9).astype(np.int64)
        if len(stamps) != len(poses):
            raise MetricError(f'{times}: {len(stamps)} times for {len(poses)} poses in {path}')
    return Trajectory(stamps, poses)


def write_kitti(path: Path | str, traj: Trajectory) -> None:
    """Write KITTI poses (3x4 row-major a line)."""
    with atomic_open(path) as out:
        np.savetxt(out, traj.poses[:, :3, :].reshape(len(traj), 12), fmt='%.9g')


def read_text(path: Path | str) -> str:
    """A trajectory file's text; MetricError naming the file when it cannot be read or is
    not text."""
    try:
        return Path(path).read_text(encoding='utf-8')
    except OSError as err:
        raise MetricError(f'{path}: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise MetricError(f'{path}: not a text trajectory file (byte '
                          f'0x{err.object[err.start]:02x} at offset {err.start})') from None


def _load_rows(path: Path | str, n_cols: int) -> np.ndarray:
    path = Path(path)
    rows = [line.split() for line in read_text(path).splitlines()
            if line.strip() and not line.lstrip().startswith('#')]
    if not rows:
        raise MetricError(f'{path}: empty trajectory file')
    for number, row in enumerate(rows, 1):
        if len(row) != n_cols:
            raise MetricError(f'{path}: line {number} has {len(row)} values, expected {n_cols}')
    try:
        return np.array(rows, dtype=np.float64)
    except ValueError as err:
        raise MetricError(f'{path}: {err}') from None
