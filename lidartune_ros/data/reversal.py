"""Reversed sequences: the frames in reverse order, each sweep mirrored in time, the truth
and the IMU re-sampled to match (the paper reverses half of its augmented copies)."""

from dataclasses import replace

import numpy as np

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.clouds import Clouds, LazyClouds, sweep_spans_ns
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory


def mirror_time(points: np.ndarray, shift_ns: int = 0) -> np.ndarray:
    """The sweep mirrored in time (t' = t_min + t_max - t) and, for absolute times, moved by
    ``shift_ns`` with its scan's stamp."""
    lay = point_time.layout(points)
    if lay is None:
        return points
    out = pointcloud.copy(points)
    t = points[lay.field]
    t = t.astype(np.int64) if t.dtype.kind in 'iu' else t  # unsigned: no wrap below 0
    moved = t.min() + t.max() - t
    if lay.absolute:
        shift = lay.to_units(shift_ns * 1e-9)
        moved = moved + (round(shift) if t.dtype.kind == 'i' else shift)
    out[lay.field] = moved
    return out


class ReversedClouds(LazyClouds):
    """The scans in reverse order, each sweep mirrored in time; absolute point times move
    with their scan's stamp (by ``shifts_ns``: new stamp minus old, in the new order)."""

    def __init__(self, base: Clouds, shifts_ns: np.ndarray) -> None:
        super().__init__(base)
        self.shifts_ns = shifts_ns

    def make(self, index: int) -> np.ndarray:
        return mirror_time(self.base[len(self) - 1 - index], int(self.shifts_ns[index]))

    @property
    def sweeps_ns(self) -> np.ndarray:
        return sweep_spans_ns(self.base)[::-1]


def reverse(seq: Sequence) -> Sequence:
    """Frames in reverse order, stamps still increasing, sweeps mirrored in time.

    The deskew reference of a mirrored sweep is its former start, so ground truth is
    re-sampled a sweep earlier on the original trajectory (extrapolated before its start).
    The IMU is mirrored as the points are (time ``t -> first + last - sweep - t``); other
    carried topics cannot be played backwards and are left out, but /tf_static.
    """
    stamps = seq.stamps_ns
    new_stamps = stamps[0] + stamps[-1] - stamps[::-1]
    shift = sweep_spans_ns(seq.clouds) if seq.gt is not None or seq.imu is not None else None
    gt = None
    if seq.gt is not None:
        gt = Trajectory(new_stamps, seq.gt.interpolate(stamps[::-1] - shift[::-1]).poses)
    imu = None if seq.imu is None else seq.imu.mirrored(
        int(stamps[0] + stamps[-1] - np.median(shift)))
    clouds = ReversedClouds(seq.clouds, new_stamps - stamps[::-1])
    return replace(seq, stamps_ns=new_stamps, clouds=clouds, gt=gt, imu=imu,
                   carried=tuple(t for t in seq.carried if t.static))
