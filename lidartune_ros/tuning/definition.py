"""What defines a study, stored with it, so a rerun with other data, metric or space is refused.

A study resumes only when its search space, fixed values, objective, data (names and content
digests of the scans and ground truth), augmentation and number of objectives are the same.
"""

import dataclasses
import hashlib
import json
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import optuna

from lidartune_ros.errors import ConfigError
from lidartune_ros.study_attrs import DEFINITION

if TYPE_CHECKING:  # the schema only: a definition is plain data
    from lidartune_ros.config import TunerConfig
    from lidartune_ros.data.sequence import Sequence


def digest(seq: 'Sequence') -> str:
    """SHA-256 (16 hex digits) of a sequence's stamps, points and ground truth."""
    h = hashlib.sha256(seq.stamps_ns.tobytes())
    for cloud in seq.clouds:
        h.update(cloud.tobytes())
    if seq.gt is not None:
        h.update(seq.gt.poses.tobytes())
    return h.hexdigest()[:16]


def study_definition(cfg: 'TunerConfig', train: Iterable['Sequence'],
                     test: Iterable['Sequence']) -> dict[str, Any]:
    """A JSON-able record of what the study's values mean."""
    obj = cfg.objective
    objective = {'metric': obj.metric, 'aggregate': obj.aggregate, 'k': obj.k,
                 'multi_objective': obj.multi_objective}
    if obj.metric == 'kitti':
        objective['lengths'] = list(obj.lengths)
    if obj.metric in ('rpe', 'ape'):
        objective.update(align=obj.align, delta=obj.delta, delta_unit=obj.delta_unit)
    return json.loads(json.dumps({
        'space': {name: dataclasses.asdict(spec) for name, spec in cfg.parameters.items()},
        'fixed': dict(cfg.fixed),
        'objective': objective,
        'train': {seq.name: digest(seq) for seq in train},
        'test': {seq.name: digest(seq) for seq in test},
        'augmentation': dataclasses.asdict(cfg.augmentation),
    }, default=str))


def differences(stored: Mapping[str, Any], current: Mapping[str, Any],
                prefix: str = '') -> list[str]:
    """``key: stored -> current`` for every leaf that differs."""
    out = []
    for key in sorted(set(stored) | set(current)):
        a, b = stored.get(key, '(none)'), current.get(key, '(none)')
        if isinstance(a, dict) and isinstance(b, dict):
            out += differences(a, b, f'{prefix}{key}.')
        elif a != b:
            out.append(f'{prefix}{key}: {a} -> {b}')
    return out


def _stored(storage: optuna.storages.BaseStorage, name: str) -> dict | None:
    """The stored definition of study ``name``; None when there is no such study."""
    for summary in optuna.get_all_study_summaries(storage, include_best_trial=False):
        if summary.study_name == name:
            return summary.user_attrs.get(DEFINITION, {})
    return None


def resume_name(storage: optuna.storages.BaseStorage, where: str, name: str,
                definition: Mapping[str, Any], how: str = 'check') -> str:
    """The study to open: ``name``, unless it holds another definition.

    ``how``: ``check`` refuses with every difference listed (``where``: the masked URL);
    ``new`` takes the first free ``name-2``, ``name-3``, ...; ``force`` resumes anyway.
    """
    stored = _stored(storage, name)
    if not stored or how == 'force':  # new, or made before definitions were stored
        return name
    diff = differences(stored, definition)
    if not diff:
        return name
    if how == 'new':
        taken = {s.study_name for s in optuna.get_all_study_summaries(storage, False)}
        return next(f'{name}-{i}' for i in range(2, len(taken) + 3)
                    if f'{name}-{i}' not in taken)
    raise ConfigError(f'study {name!r} in {where} was made with another definition: '
                      + '; '.join(diff) + ' (--new-study to start a fresh study beside it, '
                      '--force-resume to go on with this one anyway)')
