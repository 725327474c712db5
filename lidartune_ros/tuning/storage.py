"""Optuna storage, and the study opened in it; storage URLs are only ever shown masked."""

import warnings
from collections.abc import Mapping
from typing import Any

import optuna

from lidartune_ros.config import ParamSpec, StudyConfig
from lidartune_ros.errors import ConfigError
from lidartune_ros.study_attrs import DEFINITION
from lidartune_ros.tuning.definition import resume_name
from lidartune_ros.tuning.search import make_pruner, make_sampler
from lidartune_ros.tuning.storage_url import driver_url, mask_url
from lidartune_ros.tuning.workers import HEARTBEAT_S

GRACE_S = 20


def make_storage(url: str) -> optuna.storages.BaseStorage:
    """RDB storage (SQLite, PostgreSQL, MySQL) with heartbeats: a dead worker's trial is
    failed after ``GRACE_S`` and retried; ``journal:///path`` for Optuna's journal file."""
    if url.startswith('journal:///'):
        from optuna.storages.journal import JournalFileBackend
        return optuna.storages.JournalStorage(JournalFileBackend(url[len('journal:///'):]))
    kwargs = {'connect_args': {'timeout': 60}} if url.startswith('sqlite') else {}
    url = driver_url(url)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(
            url, engine_kwargs=kwargs, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S,
            heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(
                max_retry=3))


def open_study(storage: str, name: str, cfg: StudyConfig, n_objectives: int = 1,
               constrained: bool = False, definition: Mapping[str, Any] | None = None,
               resume: str = 'check', space: Mapping[str, ParamSpec] | None = None,
               ) -> optuna.Study:
    """Create or resume study ``name`` in ``storage``, refusing one of another ``definition``
    (see :func:`definition.resume_name`: ``resume`` is check, new or force); ``space``
    chooses ``sampler: auto``'s sampler."""
    try:
        backend = make_storage(storage)
        if definition is not None:
            name = resume_name(backend, mask_url(storage), name, definition, resume)
        study = optuna.create_study(storage=backend, study_name=name,
                                    directions=['minimize'] * n_objectives,
                                    sampler=make_sampler(cfg.sampler, constrained, space),
                                    pruner=make_pruner(cfg.pruner), load_if_exists=True)
    except ConfigError:
        raise
    except Exception as err:  # noqa: BLE001 - sqlalchemy/driver errors of a bad URL
        reason = mask_url(str(err).splitlines()[0]) if str(err) else type(err).__name__
        raise ConfigError(f'study.storage: cannot open {mask_url(storage)}: {reason}') from None
    if definition is not None and study.user_attrs.get(DEFINITION) != definition:
        study.set_user_attr(DEFINITION, dict(definition))  # new, older, or resumed by force
    return study
