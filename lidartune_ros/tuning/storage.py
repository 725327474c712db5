"""Optuna storage, and the study opened in it; storage URLs are only ever shown masked."""

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import optuna

from lidartune_ros.config.schema import ParamSpec, StudyConfig
from lidartune_ros.errors import ConfigError
from lidartune_ros.storage_url import make_storage, mask_url, scrub
from lidartune_ros.study_attrs import DEFINITION
from lidartune_ros.tuning.definition import resume_name
from lidartune_ros.tuning.search import make_pruner, make_sampler


def open_study(storage: str, name: str, cfg: StudyConfig, n_objectives: int = 1,
               constrained: bool = False, definition: Mapping[str, Any] | None = None,
               resume: str = 'check', space: Mapping[str, ParamSpec] | None = None,
               ) -> optuna.Study:
    """Create or resume study ``name`` in ``storage``, refusing one of another ``definition``
    (see :func:`definition.resume_name`: ``resume`` is check, new or force); ``space``
    chooses ``sampler: auto``'s sampler."""
    with _named_errors(storage):
        backend = make_storage(storage)
        if definition is not None:
            name = resume_name(backend, mask_url(storage), name, definition, resume)
        study = optuna.create_study(storage=backend, study_name=name,
                                    directions=['minimize'] * n_objectives,
                                    sampler=make_sampler(cfg.sampler, constrained, space),
                                    pruner=make_pruner(cfg.pruner), load_if_exists=True)
    if definition is not None and study.user_attrs.get(DEFINITION) != definition:
        study.set_user_attr(DEFINITION, dict(definition))  # new, older, or resumed by force
    return study


def check_storage(storage: str) -> None:
    """Connect to ``storage`` once, so that a wrong URL is a ConfigError before any node is
    started, not after."""
    with _named_errors(storage):
        make_storage(storage).get_all_studies()


@contextmanager
def _named_errors(storage: str) -> Iterator[None]:
    """A driver's error on ``storage`` as one ConfigError line, its secrets masked."""
    try:
        yield
    except ConfigError:
        raise
    except Exception as err:  # noqa: BLE001 - sqlalchemy/driver errors of a bad URL
        reason = scrub(str(err).splitlines()[0], storage) if str(err) else type(err).__name__
        raise ConfigError(f'study.storage: cannot open {mask_url(storage)}: {reason}') from None
