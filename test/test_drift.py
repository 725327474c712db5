"""Loop drift without ground truth: register the last scan to the first."""

import numpy as np
import pytest

from lidartune_ros.data import pointcloud
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import MetricError
from lidartune_ros.metrics.drift import loop_drift


def test_drift_is_the_odometry_error_over_the_loop(dense_seq):
    first, last = (pointcloud.xyz(dense_seq.clouds[i]) for i in (0, 2))
    truth = dense_seq.gt.poses[[0, 2]]
    exact = loop_drift(first, last, Trajectory(dense_seq.stamps_ns[[0, 2]], truth))
    # raw sweeps at 8 m/s are skewed by the motion during the sweep: a few cm of error
    assert exact.extra['trans_m'] < 0.12 and exact.extra['rot_deg'] < 0.3
    assert exact.extra['loop_gap_m'] == pytest.approx(
        np.linalg.norm(truth[1, :3, 3] - truth[0, :3, 3]), abs=0.12)
    drifted = truth.copy()
    drifted[1, :3, 3] += [0.4, -0.3, 0.0]  # the odometry overshot by 0.5 m
    result = loop_drift(first, last, Trajectory(dense_seq.stamps_ns[[0, 2]], drifted))
    assert result.extra['trans_m'] == pytest.approx(0.5, abs=0.12)
    assert result.value == pytest.approx(result.extra['trans_m']
                                         + np.radians(result.extra['rot_deg']))


def test_drift_needs_points(dense_seq):
    with pytest.raises(MetricError, match='at least 100 points'):
        loop_drift(np.zeros((5, 3)), np.zeros((5, 3)), dense_seq.gt)


def test_only_a_loop_passes_the_loop_check(dense_seq):
    from dataclasses import replace

    from lidartune_ros.data.trajectory import Trajectory as Traj
    from lidartune_ros.errors import SequenceError
    from lidartune_ros.metrics import Reference, make_metric

    def check_loop(seq):
        make_metric('drift', loop_min_overlap=0.5, loop_max_gap_m=5.0).check(Reference.of(seq))
    short = replace(dense_seq, stamps_ns=dense_seq.stamps_ns[:3], clouds=dense_seq.clouds[:3],
                    gt=Traj(dense_seq.stamps_ns[:3], dense_seq.gt.poses[:3]))  # 1.6 m
    check_loop(short)
    check_loop(replace(short, gt=None))
    with pytest.raises(SequenceError, match=r'small: not a loop: its ground truth ends \d+\.\d m '
                                            r'from its start \(objective.loop_max_gap_m = 5\)'):
        check_loop(dense_seq)
    with pytest.raises(SequenceError, match=r'its last scan overlaps its first by \d+% '
                                            r'\(objective.loop_min_overlap = 0.5\)'):
        check_loop(replace(dense_seq, gt=None))
