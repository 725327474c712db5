"""What every metric promises, run over each of them on the same estimates of one drive."""

import numpy as np
import pytest

from lidartune_ros.config import ObjectiveConfig
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import MetricError, SequenceError
from lidartune_ros.metrics import METRICS, Reference, evaluate, metric_for, unit_of
from lidartune_ros.simulate import simulate

OPTIONS = {'kitti': {'lengths': [1, 2, 4]}}  # the drive is ~6 m


@pytest.fixture(scope='module')
def drive():
    """8 sweeps, ~6 m: the last scan still overlaps the first (what drift registers)."""
    return simulate('vlp16', 'urban', 8, seed=5, name='short', from_rest_s=0.0)  # at speed


def _drifted(gt: Trajectory, metres: float) -> Trajectory:
    poses = gt.poses.copy()
    poses[:, 1, 3] += np.linspace(0.0, metres, len(gt))  # a sideways drift growing to ``metres``
    return Trajectory(gt.stamps_ns, poses)


@pytest.mark.parametrize('metric', sorted(METRICS))
def test_every_metric_scores_the_truth_near_0_and_more_drift_higher(drive, metric):
    results = [evaluate(metric, Reference.of(drive), _drifted(drive.gt, d),
                        **OPTIONS.get(metric, {})) for d in (0.0, 0.3, 1.0)]
    values = [r.value for r in results]
    assert values[0] < values[1] < values[2], values
    assert values[0] <= (0.1 if metric == 'drift' else 1e-9), values  # drift: GICP of 2 sweeps
    assert all(r.metric == metric and r.unit == unit_of(metric) for r in results)
    assert all(r.n_matched == len(drive) and r.n_missing == 0 for r in results)


@pytest.mark.parametrize('metric', sorted(METRICS))
def test_every_metric_is_built_from_the_objective_and_checks_its_reference(drive, metric):
    """The study's metric is the one the config names, and ``check`` refuses, before any
    trial, what it cannot score: the ground-truth metrics a sequence without one."""
    chosen = metric_for(ObjectiveConfig(metric=metric, lengths=[1, 2, 4],
                                        loop_max_gap_m=10.0, loop_min_overlap=0.3))  # 5.7 m
    assert chosen.name == metric and chosen.unit == unit_of(metric)
    chosen.check(Reference.of(drive))
    without_gt = Reference('nogt', None, drive.clouds)
    if chosen.needs_ground_truth:
        with pytest.raises(MetricError, match='nogt: no ground truth'):
            chosen.check(without_gt)
    else:
        chosen.check(without_gt)  # drift: the scans close the loop
        assert chosen.score(without_gt, drive.gt).value < 0.1
        with pytest.raises(SequenceError, match='short: not a loop: its ground truth ends 5.7 m'):
            metric_for(ObjectiveConfig(metric=metric, loop_max_gap_m=5.0)).check(
                Reference.of(drive))
