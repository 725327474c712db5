"""Run one parameter set on the target over sequences and score it (the trial body)."""

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lidartune_ros import pointcloud
from lidartune_ros.config import TunerConfig
from lidartune_ros.drift import loop_drift
from lidartune_ros.errors import MetricError, NodeError, ReplayError
from lidartune_ros.metrics import MetricResult, evaluate
from lidartune_ros.replay import LockstepPlayer, ReplayResult, cloud_messages
from lidartune_ros.sequence import Sequence
from lidartune_ros.target import Target
from lidartune_ros.trajectory import Trajectory


@dataclass(frozen=True)
class SequenceScore:
    """One sequence's score and what produced it."""

    name: str
    value: float
    result: MetricResult
    trajectory: Trajectory
    n_missing: int
    mean_scan_s: float
    wall_s: float


def check_diverged(traj: Trajectory, max_step_m: float) -> None:
    """Raise ReplayError on a non-finite pose or a jump above ``max_step_m`` between scans."""
    if not np.isfinite(traj.poses).all():
        raise ReplayError('diverged: non-finite pose in the odometry')
    if len(traj) > 1:
        steps = np.linalg.norm(np.diff(traj.positions, axis=0), axis=1)
        if steps.max() > max_step_m:
            raise ReplayError(f'diverged: jump of {steps.max():.1f} m between two scans '
                              f'(replay.max_step_m = {max_step_m:g})')


def aggregate(values: list[float], how: str, k: float = 1.0) -> float:
    """``mean`` (the paper), ``max``, ``mean+k*std`` or ``gmean`` over sequences and copies.

    ``gmean`` (geometric mean) weighs every sequence by its relative change, so one sequence
    with a large error (a failing highway run) does not outweigh the others.
    """
    if how == 'max':
        return float(np.max(values))
    if how == 'gmean':
        return float(np.exp(np.mean(np.log(np.maximum(values, 1e-12)))))
    if how.startswith('mean+'):
        factor = how[len('mean+'):-len('*std')]
        return float(np.mean(values) + (k if factor == 'k' else float(factor)) * np.std(values))
    return float(np.mean(values))


def score_trajectory(cfg: TunerConfig, seq: Sequence, est: Trajectory) -> MetricResult:
    """The objective's metric of ``est`` on ``seq``."""
    obj = cfg.objective
    if obj.metric == 'drift':
        return loop_drift(pointcloud.xyz(seq.clouds[0]), pointcloud.xyz(seq.clouds[-1]), est)
    if seq.gt is None:
        raise MetricError(f'{seq.name}: no ground truth to score against')
    options = ({'align': obj.align, 'delta': obj.delta, 'delta_unit': obj.delta_unit}
               if obj.metric in ('rpe', 'ape') else {'lengths': obj.lengths})
    return evaluate(obj.metric, seq.gt, est, max_diff_ns=int(obj.max_diff_ms * 1e6), **options)


class Evaluator:
    """Plays sequences into the target with given parameters and scores the odometry."""

    def __init__(self, cfg: TunerConfig, target: Target, player: LockstepPlayer) -> None:
        self.cfg, self.target, self.player = cfg, target, player
        self._messages: dict[str, list] = {}

    def prepare(self, values: Mapping[str, Any]) -> None:
        """Give the node ``values`` (plus ``fixed``) and a clean state."""
        values = {**self.cfg.fixed, **values}
        if self.cfg.target.mode == 'respawn':
            self.target.start(values)
            self.target.verify(values)
        else:
            self.target.ensure_live()
            try:
                self.target.set(values)
                self.target.reset()
            except NodeError:
                if not self.target.cfg.command:
                    raise
                self.target.start()  # the node we started stopped answering: start it anew
                self.target.set(values)
                self.target.reset()

    def replay(self, seq: Sequence) -> ReplayResult:
        if seq.name not in self._messages:
            self._messages[seq.name] = cloud_messages(seq)
        if self.cfg.replay.mode == 'rate':
            return self.player.play_rate(seq, self._messages[seq.name], self.cfg.replay.rate,
                                         alive=self.target.alive)
        return self.player.play(seq, self._messages[seq.name], alive=self.target.alive,
                                window=self.cfg.replay.window)

    def score(self, seq: Sequence, values: Mapping[str, Any]) -> SequenceScore:
        """Fresh node state with ``values``, replay ``seq``, score it."""
        start = time.monotonic()
        try:
            self.prepare(values)
            played = self.replay(seq)
        except (NodeError, ReplayError) as err:
            note = self.target.death_note()
            if not note:
                raise
            raise type(err)(f'{err}{note}') from None
        if played.n_missing > self.cfg.replay.max_missing_fraction * len(seq):
            raise ReplayError(f'{seq.name}: {played.n_missing} of {len(seq)} scans got no '
                              f'odometry (replay.max_missing_fraction = '
                              f'{self.cfg.replay.max_missing_fraction:g})')
        check_diverged(played.trajectory, self.cfg.replay.max_step_m)
        result = score_trajectory(self.cfg, seq, played.trajectory)
        if not np.isfinite(result.value):
            raise MetricError(f'{seq.name}: {result.metric} is {result.value}')
        times = played.scan_times_s
        return SequenceScore(seq.name, result.value, result, played.trajectory,
                             played.n_missing, float(times.mean()) if len(times) else 0.0,
                             time.monotonic() - start)
