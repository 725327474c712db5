"""Run one parameter set on the target over sequences and score it (the trial body)."""

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import LidartuneError, MetricError, NodeError, ReplayError
from lidartune_ros.metrics import MetricResult, Reference, metric_for
from lidartune_ros.ports import PlayerPort, Progress, ReplayResult, TargetPort
from lidartune_ros.tuning.modes import replay_mode, target_mode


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


class Evaluator:
    """Plays sequences into the target with given parameters and scores the odometry."""

    def __init__(self, cfg: TunerConfig, target: TargetPort, player: PlayerPort) -> None:
        self.cfg, self.target, self.player = cfg, target, player
        self.mode, self.replay_mode = target_mode(cfg.target), replay_mode(cfg.replay)
        self.metric = metric_for(cfg.objective)

    def begin(self) -> None:
        """Bring the node up (started if it is ours), before it is described."""
        self.mode.begin(self.target)

    def prepare(self, values: Mapping[str, Any]) -> None:
        """Give the node ``values`` (plus ``fixed``) and a clean state."""
        self.mode.prepare(self.target, {**self.cfg.fixed, **values})

    def replay(self, seq: Sequence, progress: Progress = lambda done: None) -> ReplayResult:
        return self.replay_mode(self.player, seq, self.target.alive, progress)

    def partial(self, seq: Sequence) -> float | None:
        """The metric over the odometry received so far in ``seq``'s replay, or None while
        nothing can be scored (no KITTI segment complete yet, a non-finite pose)."""
        try:
            value = self.metric.score(Reference.of(seq), self.player.received(seq)).value
        except LidartuneError:
            return None
        return value if np.isfinite(value) else None

    def score(self, seq: Sequence, values: Mapping[str, Any],
              progress: Progress = lambda done: None) -> SequenceScore:
        """Fresh node state with ``values``, replay ``seq`` (``progress``: scans done so
        far), score it."""
        start = time.monotonic()
        try:
            self.prepare(values)
            played = self.replay(seq, progress)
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
        result = self.metric.score(Reference.of(seq), played.trajectory)
        if not np.isfinite(result.value):
            raise MetricError(f'{seq.name}: {result.metric} is {result.value}')
        times = played.scan_times_s
        return SequenceScore(seq.name, result.value, result, played.trajectory,
                             played.n_missing, float(times.mean()) if len(times) else 0.0,
                             time.monotonic() - start)
