"""The strategies of ``target.mode`` (how a parameter set reaches the node with a clean
state) and ``replay.mode`` (how a sequence's scans go into it), one factory each."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol

from lidartune_ros.config.schema import ReplayConfig, TargetConfig
from lidartune_ros.errors import NodeError
from lidartune_ros.ports import PlayerPort, Progress, ReplayResult, TargetPort

if TYPE_CHECKING:
    from lidartune_ros.data.sequence import Sequence


class TargetMode(Protocol):
    """How the node is brought up, and how a parameter set reaches it with a clean state."""

    def begin(self, target: TargetPort) -> None: ...

    def prepare(self, target: TargetPort, values: Mapping[str, Any]) -> None: ...


class LiveMode:
    """``live``: set the parameters atomically on the running node, then its reset service;
    a node we started that stopped answering is started anew."""

    def __init__(self, restartable: bool) -> None:
        self.restartable = restartable

    def begin(self, target: TargetPort) -> None:
        target.ensure_live()

    def prepare(self, target: TargetPort, values: Mapping[str, Any]) -> None:
        target.ensure_live()
        try:
            target.set(values)
            target.reset()
        except NodeError:
            if not self.restartable:
                raise
            target.start()
            target.set(values)
            target.reset()


class RespawnMode:
    """``respawn``: a fresh node per run, started with the values (read at start-up)."""

    def begin(self, target: TargetPort) -> None:
        target.refuse_foreign_node()
        target.start()  # the node's own values, described before trial 0

    def prepare(self, target: TargetPort, values: Mapping[str, Any]) -> None:
        target.start(values)
        target.verify(values)


TARGET_MODES: dict[str, Callable[[TargetConfig], TargetMode]] = {
    'live': lambda cfg: LiveMode(restartable=bool(cfg.command)),
    'respawn': lambda cfg: RespawnMode(),
    'inprocess': lambda cfg: LiveMode(restartable=False),  # set, then a fresh pipeline
}


def target_mode(cfg: TargetConfig) -> TargetMode:
    """The strategy of ``target.mode``."""
    return TARGET_MODES[cfg.mode](cfg)


# How a sequence's scans go into the node: (player, sequence, alive, progress) -> result.
Replay = Callable[[PlayerPort, 'Sequence', Callable[[], bool], Progress], ReplayResult]


def _lockstep(cfg: ReplayConfig) -> Replay:
    def replay(player: PlayerPort, seq: Sequence, alive: Callable[[], bool],
               progress: Progress) -> ReplayResult:
        return player.play(seq, alive=alive, window=cfg.window, progress=progress)
    return replay


def _rate(cfg: ReplayConfig) -> Replay:
    def replay(player: PlayerPort, seq: Sequence, alive: Callable[[], bool],
               progress: Progress) -> ReplayResult:
        return player.play_rate(seq, cfg.rate, alive=alive, progress=progress)
    return replay


REPLAYS: dict[str, Callable[[ReplayConfig], Replay]] = {'lockstep': _lockstep, 'rate': _rate}


def replay_mode(cfg: ReplayConfig) -> Replay:
    """The strategy of ``replay.mode``: ``lockstep`` (at most ``window`` scans in flight) or
    ``rate`` (the recorded pace x ``rate``)."""
    return REPLAYS[cfg.mode](cfg)
