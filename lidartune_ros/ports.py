"""What the study talks to, without ROS: the node under tuning and the player that replays
scans into it. ``ros.target.Target`` and ``ros.replay.LockstepPlayer`` are the ROS
implementations; an in-process pipeline can be another (see ``test/test_core_without_ros.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # annotations only: the ports are pure interfaces
    import numpy as np

    from lidartune_ros.data.sequence import Sequence
    from lidartune_ros.data.trajectory import Trajectory

Progress = Callable[[int], None]  # scans done so far


@dataclass(frozen=True)
class ParamInfo:
    """What the node says of one parameter."""

    name: str
    type: str
    value: Any
    read_only: bool = False
    low: float | None = None
    high: float | None = None
    description: str = ''


def as_declared(value: Any, kind: str | None) -> Any:
    """``value`` as a parameter of type ``kind`` (``double``: 100 -> 100.0, which rclcpp
    requires), numpy scalars as Python ones."""
    if hasattr(value, 'item'):
        value = value.item()
    if kind == 'double' and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


@dataclass(frozen=True)
class ReplayResult:
    """The node's trajectory, what it missed, and its processing time per scan [s]."""

    trajectory: Trajectory
    n_missing: int
    scan_times_s: np.ndarray


class TargetPort(Protocol):
    """The odometry node under tuning: its parameters, its state, its life."""

    name: str

    def describe(self) -> dict[str, ParamInfo]: ...

    def ensure_live(self) -> None:
        """live mode: the node runs (started if it is ours and is not)."""

    def refuse_foreign_node(self) -> None:
        """Raise when another node of our name would be shared (we start our own)."""

    def start(self, values: Mapping[str, Any] | None = None) -> None:
        """A fresh node with ``values`` read at start-up (respawn mode)."""

    def verify(self, values: Mapping[str, Any]) -> None: ...

    def set(self, values: Mapping[str, Any]) -> None: ...

    def reset(self) -> None: ...

    def has_reset(self) -> bool:
        """Whether the running node offers its reset service (live mode needs it)."""

    def alive(self) -> bool: ...

    def death_note(self) -> str:
        """What the node's log says of its death, or ''."""


class PlayerPort(Protocol):
    """Replays a sequence's scans into the target and collects its odometry."""

    def play(self, seq: Sequence, *, alive: Callable[[], bool], window: int,
             progress: Progress) -> ReplayResult: ...

    def play_rate(self, seq: Sequence, rate: float, *, alive: Callable[[], bool],
                  progress: Progress) -> ReplayResult: ...

    def received(self, seq: Sequence) -> Trajectory:
        """The odometry of ``seq`` received so far (read by ``progress`` in mid-replay)."""
