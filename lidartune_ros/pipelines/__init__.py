"""Odometry pipelines without ROS, by the name ``target.pipeline`` gives them."""

import importlib
import sys
from pathlib import Path

from lidartune_ros.errors import ConfigError
from lidartune_ros.pipelines.spec import Pipeline

BUNDLED = {'kiss': 'kiss_icp', 'genz': 'genz_icp', 'genz_lio': 'genz_lio', 'rko_lio': 'rko_lio'}
FORMS = (*BUNDLED, 'evalio:NAME', 'module:attribute')


def pipeline_for(name: str, beside: Path | None = None) -> Pipeline:
    """The pipeline ``kiss``, ``genz``, ``genz_lio``, ``rko_lio``, ``evalio:NAME`` (evalio's
    NAME), or ``module:attribute``: a :class:`Pipeline` there, or a function returning one
    (the module found on the path, or in the directory ``beside``: the config's)."""
    if name in BUNDLED:
        return importlib.import_module(f'{__name__}.{BUNDLED[name]}').PIPELINE
    head, _, tail = name.partition(':')
    if head and tail and head == 'evalio':
        from lidartune_ros.pipelines.evalio import evalio_pipeline  # evalio: ~1 s to import
        return evalio_pipeline(tail)
    if not (head and tail):
        raise ConfigError(f'{name!r} is not one of {", ".join(FORMS)}')
    try:
        found = getattr(_imported(head, beside), tail)
    except ImportError as err:
        raise ConfigError(f'{name!r}: cannot import {head}: {err}') from None
    except AttributeError:
        raise ConfigError(f'{name!r}: module {head} has no {tail}') from None
    pipeline = found
    if callable(found) and not isinstance(found, Pipeline):
        try:
            pipeline = found()
        except Exception as err:  # noqa: BLE001 - the user's code: its error, one line
            raise ConfigError(f'{name!r}: {tail}() failed: {type(err).__name__}: {err}') from None
    if not isinstance(pipeline, Pipeline):
        raise ConfigError(f'{name!r}: {tail} is not a lidartune_ros.pipelines.Pipeline nor a '
                          f'function returning one')
    return pipeline


def _imported(module: str, beside: Path | None):
    if beside is None:
        return importlib.import_module(module)
    sys.path.insert(0, str(beside))
    try:
        return importlib.import_module(module)
    finally:
        sys.path.remove(str(beside))


__all__ = ['BUNDLED', 'Pipeline', 'pipeline_for']
