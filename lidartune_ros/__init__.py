"""Black-box hyper-parameter tuning of ROS 2 LiDAR odometry nodes.

``tune(load_config(path), out=...)`` runs a study from Python (:mod:`lidartune_ros.api`);
``Pipeline`` and ``Tunable`` describe an odometry for ``target.mode: inprocess``.
"""

import importlib

__version__ = '0.1.0'
_EXPORTS = {'tune': 'api', 'load_config': 'api', 'StudyResult': 'api',
            'Pipeline': 'pipelines.spec', 'Tunable': 'pipelines.spec'}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """The API's names, imported when first used (a bundled node imports none of it)."""
    if name not in _EXPORTS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'{__name__}.{_EXPORTS[name]}'), name)
