"""``study.warm_start``: the best parameter sets of earlier studies (another data set, an
older node version), tried right after the baseline."""

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna

from lidartune_ros.config.schema import ParamSpec
from lidartune_ros.errors import ConfigError, LidartuneError
from lidartune_ros.report.outputs import load_recorded_study

LOG = logging.getLogger('lidartune')


def fits(spec: ParamSpec, value: Any) -> bool:
    """Whether ``value`` lies in the space of ``spec`` (its type, range or choices)."""
    return spec.kind.contains(spec, value)


def best_params(study: optuna.Study, k: int) -> list[dict[str, Any]]:
    """The parameters of the ``k`` best complete trials (the first objective), distinct."""
    done = sorted(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)),
                  key=lambda t: t.values[0])
    picked: list[dict[str, Any]] = []
    for trial in done:
        if trial.params not in picked:
            picked.append(dict(trial.params))
        if len(picked) == k:
            break
    return picked


def warm_start(sources: Sequence[Any], k: int, space: Mapping[str, ParamSpec],
               resolve=Path) -> list[dict[str, Any]]:
    """Up to ``k`` parameter sets from each earlier study, kept to ``space``: a value outside
    it, or of a parameter it does not have, is dropped (the sampler chooses it instead)."""
    queue: list[dict[str, Any]] = []
    for i, source in enumerate(sources):
        try:
            if isinstance(source, str):
                study = load_recorded_study(resolve(source))
            else:
                study = load_recorded_study(Path('.'), source['study'], source['storage'])
        except LidartuneError as err:
            raise ConfigError(f'study.warm_start[{i}]: {err}') from None
        for params in best_params(study, k):
            kept = {n: v for n, v in params.items() if n in space and fits(space[n], v)}
            if kept and kept not in queue:
                queue.append(kept)
            if len(kept) < len(params):
                LOG.info('warm start from %s: %s not in this space, left to the sampler',
                         study.study_name, ', '.join(sorted(set(params) - set(kept))))
    return queue
