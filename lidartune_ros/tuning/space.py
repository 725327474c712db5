"""The search space: config declarations -> ``trial.suggest_*``, checked against the node,
or inferred from the node's own parameter descriptors (``parameters: auto``)."""

import fnmatch
from collections.abc import Mapping, Sequence
from typing import Any

import optuna

from lidartune_ros.config.schema import ParamSpec
from lidartune_ros.errors import ConfigError
from lidartune_ros.ports import ParamInfo
from lidartune_ros.share import shipped_space


def suggest(trial: optuna.Trial, space: Mapping[str, ParamSpec]) -> dict[str, Any]:
    """Draw one value per parameter of ``space``."""
    return {name: spec.kind.suggest(trial, name, spec) for name, spec in space.items()}


def check_against_node(space: Mapping[str, ParamSpec], fixed: Mapping[str, Any],
                       node: Mapping[str, ParamInfo], node_name: str) -> None:
    """One ConfigError listing every problem of ``space``/``fixed`` on the node."""
    problems = []
    for name in [*space, *fixed]:
        key = f'parameters.{name}' if name in space else f'fixed.{name}'
        info = node.get(name)
        if info is None:
            problems.append(f'{key}: {node_name} has no such parameter')
            continue
        if info.read_only:
            problems.append(f'{key}: read-only on {node_name}')
        if name not in space:
            continue
        spec = space[name]
        if info.type not in spec.kind.node_types:
            problems.append(f'{key}: type {spec.type} but {node_name} declares {info.type}')
        elif not spec.kind.numeric and not spec.kind.contains(spec, info.value):
            problems.append(f'{key}: the node\'s current value {info.value!r} (the baseline, '
                            f'trial 0) is not among the choices {spec.choices}; add it')
        elif info.low is not None and spec.kind.numeric and (
                spec.low < info.low or spec.high > info.high):
            problems.append(f'{key}: [{spec.low}, {spec.high}] is outside the node range '
                            f'[{info.low}, {info.high}]')
    if problems:
        raise ConfigError(f'search space does not fit {node_name}: ' + '; '.join(problems))


def baseline(space: Mapping[str, ParamSpec], node: Mapping[str, ParamInfo]) -> dict[str, Any]:
    """The node's current values of the tuned parameters (enqueued as trial 0)."""
    return {name: node[name].value for name in space}


LEFT_ALONE = ('*frame*', '*topic*', '*thread*', 'use_sim_time', 'qos_*')
TOLERANCE_WORDS = ('tolerance', 'threshold', 'criterion', 'epsilon', 'eps')


def _wants_log(name: str, low: float, high: float) -> bool:
    if low <= 0:
        return False
    return high / low > 100 or any(word in name.lower() for word in TOLERANCE_WORDS)


def curated(node_name: str, node: Mapping[str, ParamInfo]) -> tuple[dict[str, ParamSpec], str]:
    """The shipped space of one of our nodes (``config/spaces/<node>.yaml``; evalio_node: its
    pipeline's), when the node declares every parameter of it, and the file's name."""
    name = node_name.rpartition('/')[2]
    if name == 'evalio_node' and 'pipeline' in node:
        name = str(node['pipeline'].value)
    space = shipped_space(name)
    if not space or not set(space) <= set(node):
        return {}, ''
    return {k: ParamSpec(**v) for k, v in space.items()}, f'config/spaces/{name}.yaml'


def infer_space(node: Mapping[str, ParamInfo], only: Sequence[str] = (),
                exclude: Sequence[str] = (), node_name: str = '',
                full_range: bool = False) -> tuple[dict[str, ParamSpec], dict[str, str]]:
    """A search space from the node's descriptors, and how each entry was chosen.

    One of our nodes (and the C++ ``kiss_icp_node``, whose names it shares) gets its curated
    space. Otherwise declared ranges, validity bounds rather than sensible ones, are narrowed
    to x0.25..x4 around the current value (all of it with ``full_range``); numbers without a
    range get that window (log scale, marked *guessed*); bools become categorical; strings,
    read-only parameters, frames, topics and thread counts are left alone.
    """
    def wanted(name: str) -> bool:
        return (not only or any(fnmatch.fnmatch(name, g) for g in only)) and \
            not any(fnmatch.fnmatch(name, g) for g in exclude)

    shipped, source = curated(node_name, node)
    if shipped:
        space = {k: v for k, v in shipped.items() if wanted(k)}
        return space, {k: f'curated ({source})' for k in space}
    space: dict[str, ParamSpec] = {}
    how: dict[str, str] = {}
    for name, info in sorted(node.items()):
        if not wanted(name) or info.read_only or \
                any(fnmatch.fnmatch(name, g) for g in LEFT_ALONE):
            continue
        if info.type == 'bool':
            space[name], how[name] = ParamSpec(type='bool'), 'bool'
        elif info.type in ('double', 'integer'):
            kind = 'float' if info.type == 'double' else 'int'
            window = _window(info.value, kind)
            if info.low is not None and info.low < info.high:
                low, high, note = info.low, info.high, 'declared range'
                if window and not full_range and (window[0] > low or window[1] < high):
                    low, high = max(low, window[0]), min(high, window[1])
                    note = 'declared range, narrowed to x0.25..x4 (--full-range: all)'
            elif window:
                (low, high), note = window, 'guessed: x0.25..x4'
            else:
                continue  # zero or negative default and no range: nothing sensible to guess
            log = _wants_log(name, low, high) or 'x0.25..x4' in note  # a window: log
            space[name] = ParamSpec(type=kind, low=low, high=high, log=log)
            how[name] = note + (', log' if log else '')
    return space, how


def _window(value: Any, kind: str) -> tuple[float, float] | None:
    """x0.25..x4 around a positive value (integers: at least 1 apart), else None."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
        return None
    low, high = value / 4.0, value * 4.0
    if kind == 'int':
        low, high = max(1, round(low)), max(round(high), round(low) + 1)
    return low, high


def space_table(space: Mapping[str, ParamSpec], how: Mapping[str, str]) -> str:
    """The inferred space as a text table."""
    rows = [('parameter', 'type', 'low', 'high', 'how')]
    for name, spec in space.items():
        rows.append((name, spec.type, '' if spec.low is None else f'{spec.low:g}',
                     '' if spec.high is None else f'{spec.high:g}', how[name]))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    return '\n'.join('  '.join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def space_yaml(space: Mapping[str, ParamSpec]) -> dict:
    """The ``parameters:`` block of a config, for ``OUT/space.yaml``."""
    return {'parameters': {name: spec.kind.declaration(spec) for name, spec in space.items()}}
