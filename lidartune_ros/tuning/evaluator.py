"""Run one parameter set on the target over sequences and score it (the trial body)."""

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.data.conversions import IDENTITY_MOUNT, MOUNT_PARAMETER, mount_value
from lidartune_ros.data.extrinsic import imu_to_lidar
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import LidartuneError, MetricError, NodeError, ReplayError
from lidartune_ros.metrics import MetricResult, Reference, metric_for
from lidartune_ros.ports import ParamInfo, PlayerPort, Progress, ReplayResult, TargetPort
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
        self.node_info: dict[str, ParamInfo] = {}

    def begin(self) -> None:
        """Bring the node up (started if it is ours), before it is described."""
        self.mode.begin(self.target)

    def describe(self) -> dict[str, ParamInfo]:
        """The node's parameters as it declares them at the start (kept for :meth:`mount`)."""
        self.node_info = self.target.describe()
        return self.node_info

    def mount(self, seq: Sequence) -> dict[str, Any]:
        """For a node that declares ``imu_to_lidar`` (the bundled LIO nodes, which cannot read
        /tf_static themselves) and where ``fixed`` does not set it: the IMU's mount from the
        sequence's /tf_static, or identity for a sequence without one. A node started with
        a mount of its own (its params file, ``-p``) keeps it."""
        info = self.node_info.get(MOUNT_PARAMETER)
        if info is None or MOUNT_PARAMETER in self.cfg.fixed or \
                list(info.value) != IDENTITY_MOUNT:
            return {}
        pose = imu_to_lidar(seq)
        return {MOUNT_PARAMETER: IDENTITY_MOUNT if pose is None else mount_value(pose)}

    def prepare(self, values: Mapping[str, Any], seq: Sequence | None = None) -> None:
        """Give the node ``values`` (plus ``fixed``, and ``seq``'s :meth:`mount`) and a
        clean state."""
        mount = {} if seq is None else self.mount(seq)
        self.mode.prepare(self.target, {**mount, **self.cfg.fixed, **values})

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
            self.prepare(values, seq)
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
