"""The ROS networks of a study: the user's, and a private loopback one for a node we start.

``loopback``: the node we start, and the tuner's side that talks to it, keep to this host on
a ROS domain of their own (never 0, never the user's, leased so that concurrent studies on
one host do not collide). ``inherit``: they join the user's environment as it is. Either way
the tuner's own interface (``/lidartune_tuner``) stays in the environment it was started in.
"""

import fcntl
import logging
import os
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from lidartune_ros.config.schema import NETWORK_MODES as MODES
from lidartune_ros.errors import ConfigError
from lidartune_ros.ros.environment import (
    ADVISED_HIGH,
    HIGHEST_DOMAIN_ID,
    MAX_DOMAIN_ID,
    ros_environment,
)

# Fast DDS: domain d opens its UDP ports in 7400 + 250 d + [0, 250) (RTPS port mapping).
LOG = logging.getLogger('lidartune')
_WARNED: set[int] = set()  # domains warned of, once a process
PORT_BASE, DOMAIN_GAIN = 7400, 250


def network_mode(setting: str, starts_node: bool) -> str:
    """``loopback`` or ``inherit``: ``auto`` keeps a node we start on loopback and joins the
    user's network to tune a node the user runs."""
    if setting not in MODES:
        raise ConfigError(f'target.network: must be one of {", ".join(MODES)}, got {setting!r}')
    if setting == 'loopback' and not starts_node:
        raise ConfigError('target.network: loopback needs target.command (only a node the '
                          'tuner starts can be kept on loopback); use inherit to tune a '
                          'node you run')
    if setting == 'auto':
        return 'loopback' if starts_node else 'inherit'
    return setting


def user_domain(env: Mapping[str, str]) -> int:
    """``ROS_DOMAIN_ID`` of ``env`` (ROS's default 0 when unset or empty)."""
    text = env.get('ROS_DOMAIN_ID', '').strip() or '0'
    if not text.isdigit() or int(text) > HIGHEST_DOMAIN_ID:
        raise ConfigError(f'ROS_DOMAIN_ID={text!r}: must be a whole number in '
                          f'0..{HIGHEST_DOMAIN_ID} (Fast DDS\'s ports); export another one')
    domain = int(text)
    if domain > MAX_DOMAIN_ID and domain not in ADVISED_HIGH and domain not in _WARNED:
        _WARNED.add(domain)
        LOG.warning('ROS_DOMAIN_ID=%d: the ROS 2 docs advise 0..%d or %d..%d on Linux (its '
                    'DDS ports may collide with ephemeral ports)', domain, MAX_DOMAIN_ID,
                    ADVISED_HIGH.start, ADVISED_HIGH.stop - 1)
    return domain


def domains_in_use(proc_net: Iterable[Path] = (Path('/proc/net/udp'),
                                               Path('/proc/net/udp6'))) -> set[int]:
    """ROS domains with a DDS port open on this host (any process, any user)."""
    used = set()
    for path in proc_net:
        try:
            lines = path.read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            port = int(line.split()[1].rsplit(':', 1)[1], 16)
            if port >= PORT_BASE:
                used.add((port - PORT_BASE) // DOMAIN_GAIN)
    return used


@dataclass
class DomainLease:
    """A ROS domain held by this process (a lock file) until :meth:`release`."""

    domain_id: int
    _fd: int = field(repr=False, default=-1)

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def lease_domain(avoid: Iterable[int], lock_dir: Path | None = None) -> DomainLease:
    """The highest free domain in 1..MAX_DOMAIN_ID, not in ``avoid``, no DDS port open on this
    host, no other study's lease; held until released or this process ends."""
    lock_dir = Path(tempfile.gettempdir()) if lock_dir is None else lock_dir
    taken = set(avoid) | domains_in_use() | {0}
    for domain_id in range(MAX_DOMAIN_ID, 0, -1):
        if domain_id in taken:
            continue
        path = lock_dir / f'lidartune_ros-domain-{domain_id}.lock'
        try:
            fd = os.open(path, os.O_RDONLY | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError:
            continue  # another user's lock file we cannot open: theirs
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainLease(domain_id, fd)
    raise ConfigError(f'no free ROS domain in 1..{MAX_DOMAIN_ID} on this host for '
                      f'target.network: loopback; stop a study or use target.network: inherit')


@dataclass
class Network:
    """Where the target side of a study runs: ``env`` for the node we start and for the
    tuner's context that talks to it; ``lease``: the private domain (None: the user's)."""

    env: dict[str, str]
    lease: DomainLease | None = None

    @property
    def domain_id(self) -> int | None:
        return None if self.lease is None else self.lease.domain_id

    def release(self) -> None:
        if self.lease is not None:
            self.lease.release()


def target_network(mode: str, base: Mapping[str, str] | None = None) -> Network:
    """The network of a study in ``mode`` (``loopback`` or ``inherit``), from ``base``
    (default: this process's environment, the user's)."""
    base = dict(os.environ if base is None else base)
    if mode == 'inherit':
        return Network(base)
    lease = lease_domain({user_domain(base)})
    return Network(ros_environment(lease.domain_id, base), lease)
