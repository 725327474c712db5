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
    from lidartune_ros.config.schema import TunerConfig
    from lidartune_ros.data.sequence import Sequence


def digest(seq: 'Sequence') -> str:
    """SHA-256 (16 hex digits) of a sequence's stamps, points and ground truth."""
    h = hashlib.sha256(seq.stamps_ns.tobytes())
    for cloud in seq.clouds:
        h.update(cloud.tobytes())
    if seq.gt is not None:
        h.update(seq.gt.poses.tobytes())
    return h.hexdigest()[:16]


# The config keys (and sections) left out of a study's definition, and why none of them can
# change a trial's value; every other key of the schema is in it.
UNRECORDED = {
    'study.name': 'names the study', 'study.storage': 'where the study is kept',
    'study.storage_file': 'where the storage URL is read', 'study.n_trials': 'how many trials',
    'study.workers': 'how many trials run at once', 'study.timeout_min': 'when to stop',
    'study.max_consecutive_fails': 'when to stop', 'study.warm_start': 'which trials run first',
    'study.warm_start_k': 'which trials run first',
    'study.reuse_interrupted_runs': 'which runs are replayed again, not what they score',
    'study.sampler.seed': 'which values are drawn next (each worker draws with a seed of its own)',
    'target.startup_timeout_s': 'how long a node may take to come up',
    'target.network': 'which network the node is on',
    'parameters': 'recorded as the space (the inferred one with parameters: auto)',
    'auto_space': 'what it infers is recorded as the space',
    'data': 'read into the sequences, recorded as their digests (train, test)',
    'base_dir': 'where the relative paths start',
}


NAMED = ('train', 'test', 'space', 'fixed')  # sections keyed by the user's names


def study_definition(cfg: 'TunerConfig', train: Iterable['Sequence'],
                     test: Iterable['Sequence']) -> dict[str, Any]:
    """A JSON-able record of what the study's values mean: every config key but those of
    :data:`UNRECORDED`, the space, and the sequences' digests."""
    record = {name: _recorded(getattr(cfg, name), name)
              for name in (f.name for f in dataclasses.fields(cfg)) if name not in UNRECORDED}
    return json.loads(json.dumps({
        **record,
        'space': {name: dataclasses.asdict(spec) for name, spec in cfg.parameters.items()},
        'train': {seq.name: digest(seq) for seq in train},
        'test': {seq.name: digest(seq) for seq in test},
    }, default=str))


def _recorded(value: Any, key: str) -> Any:
    """``value`` (a config section) as plain data, without its unrecorded keys."""
    if not dataclasses.is_dataclass(value):
        return value
    return {f.name: _recorded(getattr(value, f.name), f'{key}.{f.name}')
            for f in dataclasses.fields(value) if f'{key}.{f.name}' not in UNRECORDED}


def differences(stored: Mapping[str, Any], current: Mapping[str, Any],
                prefix: str = '') -> list[str]:
    """``key: stored -> current`` for every leaf that differs; a config key the stored
    definition does not have (it was recorded before the key was) is not a difference, a
    sequence, parameter or fixed value added is."""
    named = prefix.split('.')[0] in NAMED
    out = []
    for key in sorted(set(stored) | set(current)):
        if key not in stored and not named:
            continue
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
