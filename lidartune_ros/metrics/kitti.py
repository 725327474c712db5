"""The KITTI devkit's relative error (``evaluate_odometry.cpp``), exactly."""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lidartune_ros.config.schema import KITTI_LENGTHS
from lidartune_ros.data.trajectory import (
    Trajectory,
    matched_poses,
    path_distances,
    rotation_angle,
)
from lidartune_ros.errors import MetricError
from lidartune_ros.metrics.result import MetricResult, Reference, ns

KITTI_STEP = 10


@dataclass(frozen=True)
class SegmentErrors:
    """Per-segment KITTI errors: translation [m/m], rotation [rad/m], segment length [m]."""

    t_err: np.ndarray
    r_err: np.ndarray
    length: np.ndarray


def kitti_segment_errors(gt: np.ndarray, est: np.ndarray,
                         lengths: Iterable[float] = KITTI_LENGTHS,
                         step: int = KITTI_STEP) -> SegmentErrors:
    """Devkit ``calcSequenceErrors`` on matched (N, 4, 4) pose arrays."""
    if gt.shape != est.shape or gt.ndim != 3:
        raise MetricError(f'need equally many poses, got {gt.shape} and {est.shape}')
    dist = path_distances(gt)
    t_err, r_err, seg_len = [], [], []
    firsts = np.arange(0, len(gt), step)
    for length in lengths:
        last = np.searchsorted(dist, dist[firsts] + length, side='right')
        ok = last < len(gt)
        first, last = firsts[ok], last[ok]
        if not len(first):
            continue
        delta_gt = np.linalg.inv(gt[first]) @ gt[last]
        delta_est = np.linalg.inv(est[first]) @ est[last]
        error = np.linalg.inv(delta_est) @ delta_gt
        t_err.append(np.linalg.norm(error[:, :3, 3], axis=1) / length)
        r_err.append(rotation_angle(error[:, :3, :3]) / length)
        seg_len.append(np.full(len(first), float(length)))
    if not t_err:
        return SegmentErrors(np.zeros(0), np.zeros(0), np.zeros(0))
    return SegmentErrors(np.concatenate(t_err), np.concatenate(r_err), np.concatenate(seg_len))


def kitti_segments(pairs: Sequence[tuple[Trajectory, Trajectory]],
                   lengths: Iterable[float] = KITTI_LENGTHS, max_diff_ns: int = 1_000_000,
                   ) -> tuple[SegmentErrors, int, int, int]:
    """Every KITTI segment of every (gt, est) pair, pooled; and the poses matched, missing
    and unmatched."""
    lengths = tuple(lengths)
    parts, matched, missing, unmatched = [], 0, 0, 0
    for gt, est in pairs:
        gt_m, est_m, assoc = matched_poses(gt, est, max_diff_ns)
        matched, missing = matched + len(assoc.ref_index), missing + assoc.n_missing
        unmatched += assoc.n_unmatched
        parts.append(kitti_segment_errors(gt_m.poses, est_m.poses, lengths))
    pooled = SegmentErrors(*(np.concatenate([getattr(p, f) for p in parts])
                             for f in ('t_err', 'r_err', 'length')))
    return pooled, matched, missing, unmatched


def kitti_rte(pairs: Sequence[tuple[Trajectory, Trajectory]],
              lengths: Iterable[float] = KITTI_LENGTHS,
              max_diff_ns: int = 1_000_000) -> MetricResult:
    """KITTI relative error pooled over all segments of all (gt, est) pairs."""
    lengths = tuple(lengths)
    segments, matched, missing, unmatched = kitti_segments(pairs, lengths, max_diff_ns)
    if not len(segments.t_err):
        longest = max(path_distances(gt.poses)[-1] for gt, _ in pairs)
        raise MetricError(f'no KITTI segment fits: the path is {longest:.1f} m, shortest '
                          f'segment length is {min(lengths)} m (set objective.lengths)')
    t_pct = float(np.mean(segments.t_err) * 100.0)
    r_deg = float(np.degrees(np.mean(segments.r_err)) * 100.0)
    return MetricResult('kitti', t_pct, '%', matched, missing, unmatched, len(segments.t_err),
                        {'t_err_pct': t_pct, 'r_err_deg_per_100m': r_deg})


@dataclass(frozen=True)
class Kitti:
    """``kitti``: translation error [%] over segments of ``lengths`` metres of path."""

    name: ClassVar[str] = 'kitti'
    unit: ClassVar[str] = '%'
    needs_ground_truth: ClassVar[bool] = True
    lengths: Sequence[float] = KITTI_LENGTHS
    max_diff_ms: float = 1.0

    def check(self, ref: Reference) -> None:
        ref.ground_truth()

    def score(self, ref: Reference, est: Trajectory) -> MetricResult:
        return kitti_rte([(ref.ground_truth(), est)], self.lengths, ns(self.max_diff_ms))
