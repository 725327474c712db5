"""The search space: config declarations -> ``trial.suggest_*``, checked against the node."""

from collections.abc import Mapping
from typing import Any

import optuna

from lidartune_ros.config import ParamSpec
from lidartune_ros.errors import ConfigError
from lidartune_ros.target import ParamInfo


def suggest(trial: optuna.Trial, space: Mapping[str, ParamSpec]) -> dict[str, Any]:
    """Draw one value per parameter of ``space``."""
    values: dict[str, Any] = {}
    for name, spec in space.items():
        if spec.type == 'float':
            values[name] = trial.suggest_float(name, spec.low, spec.high, log=spec.log,
                                               step=spec.step)
        elif spec.type == 'int':
            values[name] = trial.suggest_int(name, int(spec.low), int(spec.high), log=spec.log,
                                             step=int(spec.step or 1))
        elif spec.type == 'bool':
            values[name] = trial.suggest_categorical(name, [False, True])
        else:
            values[name] = trial.suggest_categorical(name, spec.choices)
    return values


_COMPATIBLE = {'float': ('double',), 'int': ('integer',), 'bool': ('bool',),
               'categorical': ('bool', 'integer', 'double', 'string')}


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
        if info.type not in _COMPATIBLE[spec.type]:
            problems.append(f'{key}: type {spec.type} but {node_name} declares {info.type}')
        elif info.low is not None and spec.type in ('float', 'int') and (
                spec.low < info.low or spec.high > info.high):
            problems.append(f'{key}: [{spec.low}, {spec.high}] is outside the node range '
                            f'[{info.low}, {info.high}]')
    if problems:
        raise ConfigError(f'search space does not fit {node_name}: ' + '; '.join(problems))


def baseline(space: Mapping[str, ParamSpec], node: Mapping[str, ParamInfo]) -> dict[str, Any]:
    """The node's current values of the tuned parameters (enqueued as trial 0)."""
    return {name: node[name].value for name in space}
