"""The strategies of ``target.mode`` (how a parameter set reaches the node with a clean
state) and ``replay.mode`` (how a sequence's scans go into it), one factory each."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol

from lidartune_ros.config.schema import ReplayConfig, TargetConfig
from lidartune_ros.errors import NodeError
from lidartune_ros.ports import PlayerPort, Progress, ReplayResult, TargetPort

if TYPE_CHECKING:
    from lidartune_ros.data.sequence import Sequence

LOG = logging.getLogger('lidartune')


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
        if not target.has_reset():
            raise NodeError(f'{target.name} offers no reset service (~/reset, a '
                            f'std_srvs/Trigger; or target.reset_service), which live mode needs '
                            f'to clear its map between runs: use target.mode: respawn (or auto)')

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


class AutoMode:
    """``auto``: live when the node offers its reset service, else respawn (a node that reads
    its parameters only at start-up, as the upstream C++ ones); chosen once the node is up."""

    def __init__(self, cfg: TargetConfig) -> None:
        self.cfg = cfg
        self.chosen: TargetMode | None = None

    def begin(self, target: TargetPort) -> None:
        target.ensure_live()
        if target.has_reset():
            self.chosen = LiveMode(restartable=bool(self.cfg.command))
        elif self.cfg.command:
            self.chosen = RespawnMode()
        else:
            raise NodeError(f'{target.name} offers no reset service (~/reset) and '
                            f'target.command is empty: give the command that starts the node '
                            f'(each run then starts it anew), or a node with ~/reset')
        LOG.info('target.mode auto: %s (%s)', 'live' if isinstance(self.chosen, LiveMode)
                 else 'respawn', 'the node resets' if isinstance(self.chosen, LiveMode)
                 else 'the node has no reset service: a fresh node per run')
        self.chosen.begin(target)

    def prepare(self, target: TargetPort, values: Mapping[str, Any]) -> None:
        self.chosen.prepare(target, values)


TARGET_MODES: dict[str, Callable[[TargetConfig], TargetMode]] = {
    'auto': AutoMode,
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
