"""A pipeline run in this process as the study's target and player at once (``target.mode:
inprocess``): no node and no DDS, the registration the bundled node runs on the same scans."""

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.extrinsic import imu_to_lidar
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import NodeError
from lidartune_ros.pipelines.spec import Inertial, LidarOdometry, Pipeline
from lidartune_ros.ports import ParamInfo, Progress, ReplayResult, as_declared


class InProcessTarget:
    """:class:`~lidartune_ros.ports.TargetPort` and :class:`~lidartune_ros.ports.PlayerPort`
    over ``pipeline``, named like its bundled node; ``set`` refuses what the node would."""

    def __init__(self, pipeline: Pipeline) -> None:
        self.pipeline = pipeline
        self.name = f'/{pipeline.node}'
        self.values = pipeline.defaults()
        self.odometry: LidarOdometry | Inertial | None = None
        self.stamps: list[int] = []
        self.poses: list[np.ndarray] = []
        self.times: list[float] = []  # [s] per scan
        self._imu_done = 0  # IMU messages of the sequence given to the pipeline

    # -- TargetPort ---------------------------------------------------------------------
    def describe(self) -> dict[str, ParamInfo]:
        return {name: ParamInfo(name, spec.kind, self.values[name], low=spec.low,
                                high=spec.high, description=spec.description)
                for name, spec in self.pipeline.tunables.items()}

    def set(self, values: Mapping[str, Any]) -> None:
        """Take ``values`` (effective at the next ``reset``); a refusal raises NodeError."""
        tunables = self.pipeline.tunables
        unknown = sorted(set(values) - set(tunables))
        new = {**self.values, **{name: as_declared(value, tunables[name].kind)
                                 for name, value in values.items() if name in tunables}}
        reasons = [f'{name}: no such parameter' for name in unknown] + [
            reason for name in values if name in tunables
            if (reason := _type_refusal(name, new[name], tunables[name].default)
                or tunables[name].refusal(name, new[name]))]
        reasons += [reason] if not reasons and (reason := self.pipeline.refusal(new)) else []
        if reasons:
            raise NodeError(f'{self.name} rejected {dict(values)}: {reasons[0]}')
        self.values = new

    def reset(self) -> None:
        """A fresh pipeline (an empty map) with the values set."""
        self.odometry = self.pipeline.build(dict(self.values))

    def has_reset(self) -> bool:
        return True

    def start(self, values: Mapping[str, Any] | None = None) -> None:
        self.set(values or {})
        self.reset()

    def ensure_live(self) -> None:
        if self.odometry is None:
            self.reset()

    def refuse_foreign_node(self) -> None:
        """Nothing to share: the pipeline lives in this process."""

    def verify(self, values: Mapping[str, Any]) -> None:
        """``set`` took every value or raised."""

    def alive(self) -> bool:
        return True

    def death_note(self) -> str:
        return ''

    # -- PlayerPort ---------------------------------------------------------------------
    def play(self, seq: Sequence, *, alive: Callable[[], bool] = lambda: True, window: int = 1,
             progress: Progress = lambda done: None) -> ReplayResult:
        """Every scan registered in order (:meth:`register`)."""
        self.ensure_live()
        mount = imu_to_lidar(seq) if self.pipeline.inertial else None
        if mount is not None and not np.allclose(mount, np.eye(4)):  # else: as built
            self.odometry.mount_imu(mount)
        self.stamps, self.poses, self.times, self._imu_done = [], [], [], 0
        for index in range(len(seq)):
            self.register(seq, index)
            progress(index + 1)
        return ReplayResult(self.received(seq), 0, np.array(self.times))

    def register(self, seq: Sequence, index: int) -> float:
        """Scan ``index`` of ``seq`` (after the IMU messages up to its end, for an inertial
        pipeline; the scans before it registered already); its pose and the seconds it took
        kept, and returned. A pipeline error is a NaN pose, as the node answers it."""
        cloud, stamp = seq.clouds[index], int(seq.stamps_ns[index])
        start = time.perf_counter()
        point_s, _ = point_time.point_times(cloud, stamp)
        try:
            if self.pipeline.inertial:
                self._imu_done = self._register_inertial(seq, cloud, point_s, stamp,
                                                         self._imu_done)
            else:
                self.odometry.register_frame(pointcloud.xyz(cloud), point_s)
            pose = np.array(self.odometry.last_pose, dtype=np.float64)
        except Exception:  # noqa: BLE001 - the pipeline's own (RKO-LIO's RegistrationError is
            # no RuntimeError): a NaN pose, as the node answers, and the trial FAILs diverged
            pose = np.full((4, 4), np.nan)
        self.times.append(time.perf_counter() - start)
        self.stamps.append(stamp)
        self.poses.append(pose)
        return self.times[-1]

    def _register_inertial(self, seq: Sequence, cloud: np.ndarray, point_s: np.ndarray,
                           stamp: int, imu_done: int) -> int:
        """The IMU messages up to the scan's end, then the scan; returns the IMU fed so far."""
        times_ns = point_time.absolute_times_ns(point_s, stamp)
        end = point_time.sweep_end_ns(point_s, stamp)
        imu = seq.imu
        if imu is not None:
            due = int(np.searchsorted(imu.stamps_ns, end, side='right'))
            for k in range(imu_done, due):
                self.odometry.add_imu(int(imu.stamps_ns[k]), imu.linear_acceleration[k],
                                      imu.angular_velocity[k])
            imu_done = max(imu_done, due)
        self.odometry.register_scan(cloud, times_ns, stamp)
        return imu_done

    def play_rate(self, seq: Sequence, rate: float, *, alive: Callable[[], bool] = lambda: True,
                  progress: Progress = lambda done: None) -> ReplayResult:
        """As ``play``: in-process there is no pace to keep."""
        return self.play(seq, alive=alive, progress=progress)

    def received(self, seq: Sequence) -> Trajectory:
        return Trajectory(np.array(self.stamps, dtype=np.int64),
                          np.array(self.poses).reshape(-1, 4, 4))


def replay_in_process(pipeline: Pipeline, seq: Sequence,
                      values: Mapping[str, Any] | None = None) -> ReplayResult:
    """``seq`` through a fresh ``pipeline`` with ``values`` (the others: its defaults)."""
    target = InProcessTarget(pipeline)
    target.start(values)
    return target.play(seq)


def _type_refusal(name: str, value: Any, default: Any) -> str:
    """Why ``value`` cannot be a parameter typed like ``default`` (as rclpy refuses), or ''."""
    numeric = isinstance(default, float) and isinstance(value, int | float)
    if type(value) is type(default) or numeric and not isinstance(value, bool):
        return ''
    return f'{name}: {value!r} is not of type {type(default).__name__}'
