"""An odometry pipeline as the tuner sees it, without ROS: its tunable parameters and how
to build it from their values. The bundled ROS nodes (``ros/nodes``) and the in-process
target (``target.mode: inprocess``) run the same :class:`Pipeline`."""

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Tunable:
    """A pipeline parameter: default, bounds, description."""

    default: float | int | bool | str
    low: float | int | None = None
    high: float | int | None = None
    description: str = ''

    def refusal(self, name: str, value: Any) -> str:
        """Why ``value`` is outside the bounds, or ''."""
        if self.low is not None and not self.low <= value <= self.high:
            return f'{name}: {value} is outside [{self.low}, {self.high}]'
        return ''

    @property
    def kind(self) -> str:
        """Its ROS parameter type: ``bool``, ``integer``, ``double`` or ``string``."""
        return {bool: 'bool', int: 'integer', float: 'double'}.get(type(self.default), 'string')


class LidarOdometry(Protocol):
    """A LiDAR-only pipeline (KISS-ICP's face)."""

    last_pose: np.ndarray

    def register_frame(self, points: np.ndarray, times: np.ndarray) -> Any:
        """``points``: N x 3; ``times``: each point's time in the sweep, empty for none."""


class Inertial(Protocol):
    """A LiDAR-inertial pipeline."""

    last_pose: np.ndarray

    def mount_imu(self, imu_to_lidar: np.ndarray) -> None:
        """The IMU's pose in the LiDAR frame, before any measurement; called only for a mount
        other than identity (a pipeline without the method takes the IMU at the LiDAR)."""

    def add_imu(self, stamp_ns: int, acceleration: np.ndarray,
                angular_velocity: np.ndarray) -> None: ...

    def register_scan(self, points: np.ndarray, times_ns: np.ndarray, stamp_ns: int) -> None:
        """``points``: the cloud's structured points; ``times_ns``: each point's absolute
        time, empty when the cloud has none."""


@dataclass(frozen=True)
class Pipeline:
    """``build(values)`` makes a fresh pipeline (an empty map) from every tunable's value;
    ``node`` and ``odom_topic`` are the bundled ROS node's that runs it; ``ranges``: a
    (min, max) pair of tunables to keep ordered; ``check``: why a set of values (every
    tunable's) would break the pipeline, or '' (what its bounds cannot say)."""

    name: str
    node: str
    odom_topic: str
    tunables: Mapping[str, Tunable]
    build: Callable[[dict], LidarOdometry | Inertial]
    inertial: bool = False
    ranges: tuple[str, str] | None = ('data.min_range', 'data.max_range')
    check: Callable[[Mapping[str, Any]], str] = lambda values: ''

    def defaults(self) -> dict[str, Any]:
        return {name: spec.default for name, spec in self.tunables.items()}

    def refusal(self, values: Mapping[str, Any]) -> str:
        """Why ``values`` (every tunable's) cannot be set: the ``ranges`` pair out of order,
        or ``check``'s reason; '' when they can."""
        low, high = self.ranges or (None, None)
        if low is not None and values[low] >= values[high]:
            return f'{low} must be below {high}'
        return self.check(values)

    def renamed(self, names: Mapping[str, str]) -> 'Pipeline':
        """This pipeline with its tunables under other names (``names``: ours -> theirs,
        the others kept), as another node declares them."""
        theirs = {name: names.get(name, name) for name in self.tunables}
        ours = {v: k for k, v in theirs.items()}

        def back(values: Mapping[str, Any]) -> dict[str, Any]:
            return {ours.get(name, name): value for name, value in values.items()}
        return replace(self, tunables={theirs[n]: t for n, t in self.tunables.items()},
                       build=lambda values: self.build(back(values)),
                       ranges=None if self.ranges is None else
                       (theirs[self.ranges[0]], theirs[self.ranges[1]]),
                       check=lambda values: self.check(back(values)))


def sectioned_config(config: Any, values: dict) -> Any:
    """Set dotted values (``section.key``) on a pydantic config with sections, e.g. KISSConfig."""
    for name, value in values.items():
        section, key = name.split('.')
        setattr(getattr(config, section), key, value)
    return config
