"""Optuna storage and sampler choice; storage URLs are only ever shown masked."""

import re

import optuna

from lidartune_ros.config import SamplerConfig
from lidartune_ros.errors import ConfigError


def mask_url(url: str) -> str:
    """``postgresql://user:secret@host/db`` -> ``postgresql://user:***@host/db``."""
    return re.sub(r'(://[^:/@]+:)[^@]*@', r'\1***@', url)


def make_sampler(cfg: SamplerConfig) -> optuna.samplers.BaseSampler:
    if cfg.type == 'random':
        return optuna.samplers.RandomSampler(seed=cfg.seed)
    return optuna.samplers.TPESampler(seed=cfg.seed, n_startup_trials=cfg.n_startup_trials,
                                      constant_liar=True)


def open_study(storage: str, name: str, sampler: SamplerConfig) -> optuna.Study:
    """Create or resume study ``name`` in ``storage``."""
    try:
        return optuna.create_study(storage=storage, study_name=name, direction='minimize',
                                   sampler=make_sampler(sampler), load_if_exists=True)
    except Exception as err:  # noqa: BLE001 - sqlalchemy/driver errors of a bad URL
        reason = mask_url(str(err).splitlines()[0]) if str(err) else type(err).__name__
        raise ConfigError(f'study.storage: cannot open {mask_url(storage)}: {reason}') from None
