"""How the next parameters are chosen and a trial is cut short: one factory for samplers and
one for pruners. Their ports are Optuna's own ``BaseSampler`` and ``BasePruner``."""

import importlib.util
import logging
import warnings
from collections.abc import Callable, Mapping

import numpy as np
import optuna

from lidartune_ros.config.schema import ParamSpec, PrunerConfig, SamplerConfig
from lidartune_ros.study_attrs import SCAN_RATE_VIOLATION

LOG = logging.getLogger('lidartune')
Constraints = Callable[[optuna.trial.FrozenTrial], tuple[float]] | None
GP_MAX_PARAMS = 10  # ``auto``: GP up to this many parameters, at most one of them categorical


def scan_rate_constraint(trial: optuna.trial.FrozenTrial) -> tuple[float]:
    """<= 0 when the node kept up with ``objective.min_scans_per_s`` (set by the objective)."""
    return (trial.user_attrs.get(SCAN_RATE_VIOLATION, 0.0),)


def _tpe(cfg: SamplerConfig, constraints: Constraints) -> optuna.samplers.BaseSampler:
    # constant_liar: workers sharing the study do not all sample next to the same best trial
    return optuna.samplers.TPESampler(seed=cfg.seed, n_startup_trials=cfg.n_startup_trials,
                                      constant_liar=True, constraints_func=constraints)


def _random(cfg: SamplerConfig, constraints: Constraints) -> optuna.samplers.BaseSampler:
    return optuna.samplers.RandomSampler(seed=cfg.seed)  # samples blind: nothing to constrain


def _gp(cfg: SamplerConfig, constraints: Constraints) -> optuna.samplers.BaseSampler:
    with warnings.catch_warnings():  # experimental in Optuna
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.GPSampler(seed=cfg.seed, n_startup_trials=cfg.n_startup_trials,
                                         constraints_func=constraints)


def has_gp() -> bool:
    """Optuna's GPSampler runs on PyTorch, an optional dependency (``lidartune_ros[gp]``)."""
    return importlib.util.find_spec('torch') is not None


def auto_sampler(space: Mapping[str, ParamSpec]) -> str:
    """``auto``: GP for a small, mostly continuous space (at most ``GP_MAX_PARAMS``
    parameters, at most one bool or categorical), where a Gaussian process models the error
    surface well in few trials; TPE for the rest, and whenever PyTorch is missing."""
    categorical = sum(not spec.kind.numeric for spec in space.values())
    if 0 < len(space) <= GP_MAX_PARAMS and categorical <= 1:
        if has_gp():
            return 'gp'
        LOG.info("sampler auto: TPE, as PyTorch (for GP) is not installed")
    return 'tpe'


SAMPLERS: dict[str, Callable[[SamplerConfig, Constraints], optuna.samplers.BaseSampler]] = {
    'tpe': _tpe, 'random': _random, 'gp': _gp, 'auto': _tpe}


def trial_seed(seed: int, counted: int) -> int:
    """The sampler seed for a study's ``counted``-th trial (a 32-bit draw of both)."""
    return int(np.random.SeedSequence([seed, counted]).generate_state(1)[0])


def make_sampler(cfg: SamplerConfig, constrained: bool = False,
                 space: Mapping[str, ParamSpec] | None = None) -> optuna.samplers.BaseSampler:
    """The sampler of ``study.sampler`` (``auto`` chosen for ``space``); ``constrained``:
    it keeps to the scan rate."""
    kind = auto_sampler(space or {}) if cfg.type == 'auto' else cfg.type
    return SAMPLERS[kind](cfg, scan_rate_constraint if constrained else None)


class PatiencePruner(optuna.pruners.BasePruner):
    """Prunes a trial whose value at a step (from ``warmup_steps`` on) is above ``factor``
    times the best complete trial's value at the same step (with ``objective.report_every``:
    inside a run)."""

    def __init__(self, factor: float = 1.5, warmup_steps: int = 0) -> None:
        self.factor, self.warmup_steps = factor, warmup_steps

    def prune(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> bool:
        step = trial.last_step
        if step is None or step < self.warmup_steps:
            return False
        try:
            best = study.best_trial
        except ValueError:  # nothing complete yet
            return False
        reference = best.intermediate_values.get(step)
        return reference is not None and trial.intermediate_values[step] > \
            self.factor * reference


def _wilcoxon(cfg: PrunerConfig) -> optuna.pruners.BasePruner:
    with warnings.catch_warnings():  # experimental since Optuna 3.6
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        # it counts the runs done (steps 0..k: k + 1), so step warmup_steps is the first test
        return optuna.pruners.WilcoxonPruner(
            p_threshold=0.1, n_startup_steps=cfg.warmup_steps + 1 if cfg.warmup_steps else 2)


PRUNERS: dict[str, Callable[[PrunerConfig], optuna.pruners.BasePruner]] = {
    'none': lambda _cfg: optuna.pruners.NopPruner(),
    'median': lambda cfg: optuna.pruners.MedianPruner(n_startup_trials=4,
                                                      n_warmup_steps=cfg.warmup_steps),
    'wilcoxon': _wilcoxon,
    # the resource is the step: a run, or with objective.report_every the scans replayed;
    # the warm-up is the first rung (min_resource), the later ones its multiples
    'successive_halving': lambda cfg: optuna.pruners.SuccessiveHalvingPruner(
        min_resource=cfg.warmup_steps or 'auto'),
    'hyperband': lambda cfg: optuna.pruners.HyperbandPruner(min_resource=cfg.warmup_steps or 1),
    'patience': lambda cfg: PatiencePruner(cfg.factor, cfg.warmup_steps),
}


def make_pruner(cfg: PrunerConfig | str) -> optuna.pruners.BasePruner:
    """The pruner of ``study.pruner`` (a trial's steps are its training runs, or the scans
    replayed with ``objective.report_every``)."""
    cfg = PrunerConfig(type=cfg) if isinstance(cfg, str) else cfg
    return PRUNERS[cfg.type](cfg)
