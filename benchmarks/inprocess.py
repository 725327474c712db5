"""KISS-ICP in this process as the tuner's target and player at once (no DDS): the tuner's
own study loop (samplers, pruners, in-run reports) at the cost of the registration alone."""

import time

import numpy as np
from kiss_icp.kiss_icp import KissICP

from lidartune_ros.data import pointcloud
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.pipelines.kiss_icp import TUNABLES, kiss_config
from lidartune_ros.ports import ParamInfo, ReplayResult


class InProcessKiss:
    """Declares the bundled ``kiss_icp_node``'s parameters; ``fixed`` always applies."""

    name = '/kiss_icp_node'

    def __init__(self, fixed: dict | None = None) -> None:
        self.fixed = dict(fixed or {})
        self.values = {name: spec.default for name, spec in TUNABLES.items()}
        self.poses: list[np.ndarray] = []

    def describe(self) -> dict[str, ParamInfo]:
        kinds = {bool: 'bool', int: 'integer', float: 'double'}
        return {name: ParamInfo(name, kinds[type(spec.default)], self.values[name],
                                low=spec.low, high=spec.high)
                for name, spec in TUNABLES.items()}

    def set(self, values) -> None:
        self.values.update(values)

    def reset(self) -> None:
        self.pipeline = KissICP(kiss_config({**self.values, **self.fixed}))

    def start(self, values=None) -> None:
        self.set(values or {})
        self.reset()

    def ensure_live(self) -> None:
        if not hasattr(self, 'pipeline'):
            self.reset()

    def refuse_foreign_node(self) -> None: ...
    def verify(self, values) -> None: ...
    def alive(self) -> bool: return True
    def death_note(self) -> str: return ''

    def play(self, seq, *, alive, window, progress) -> ReplayResult:
        self.poses, times = [], []
        for done, cloud in enumerate(seq.clouds, 1):
            start = time.perf_counter()
            self.pipeline.register_frame(pointcloud.xyz(cloud), cloud['t'].astype(np.float64))
            times.append(time.perf_counter() - start)
            self.poses.append(self.pipeline.last_pose.copy())
            progress(done)
        return ReplayResult(self.received(seq), 0, np.array(times))

    def play_rate(self, seq, rate, *, alive, progress) -> ReplayResult:
        return self.play(seq, alive=alive, window=1, progress=progress)

    def received(self, seq) -> Trajectory:
        return Trajectory(seq.stamps_ns[:len(self.poses)], np.array(self.poses).reshape(-1, 4, 4))
