"""A trial's objective: its values replayed on every training run -> one score (or two)."""

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import optuna

from lidartune_ros.config.schema import aggregate_rule
from lidartune_ros.errors import LidartuneError, MetricError
from lidartune_ros.progress import scan_bar
from lidartune_ros.study_attrs import (
    BASELINE,
    FAIL_REASON,
    MEAN_SCAN_MS,
    REUSED,
    SCAN_RATE_VIOLATION,
    SCANS,
    SEQ_PREFIX,
    WORKER,
    seq_attr,
)
from lidartune_ros.tuning.space import suggest
from lidartune_ros.tuning.stop_rules import INTERRUPTED
from lidartune_ros.tuning.workers import worker_id

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.config.schema import TunerConfig
    from lidartune_ros.data.sequence import Sequence
    from lidartune_ros.tuning.dataset import Data
    from lidartune_ros.tuning.evaluator import Evaluator, SequenceScore

LOG = logging.getLogger('lidartune')


class Objective:
    """``objective(trial)``: the aggregate error of the trial's values over the training
    runs (and the mean ms per scan, multi-objective); reports to the pruner as it goes."""

    def __init__(self, cfg: 'TunerConfig', evaluator: 'Evaluator', data: 'Data',
                 on_run: 'Callable[[int, Sequence, SequenceScore], None]') -> None:
        self.cfg, self.evaluator, self.data = cfg, evaluator, data
        self.on_run = on_run  # trial number, the run, its score: each run as it ends
        self.rule = aggregate_rule(cfg.objective.aggregate, cfg.objective.k)  # parsed once
        self.eta = ''  # the study's ETA, shown beside each run's progress bar

    def order(self, trial: optuna.Trial) -> list[int]:
        """Training runs in order; shuffled per trial for the Wilcoxon pruner (its docs)."""
        order = list(range(len(self.data.train)))
        if self.cfg.study.pruner.type == 'wilcoxon':
            np.random.default_rng([self.cfg.study.sampler.seed, trial.number]).shuffle(order)
        return order

    def in_run(self) -> int:
        """Scans between the pruner's looks inside a run; 0: once per run (the steps are
        then the runs; the Wilcoxon pruner compares runs, so it always has them)."""
        obj, pruner = self.cfg.objective, self.cfg.study.pruner.type
        return 0 if obj.multi_objective or pruner in ('none', 'wilcoxon') else obj.report_every

    def _looks(self, trial: optuna.Trial, seq: 'Sequence', replayed: list[int],
               tick: Callable[[int], None]) -> Callable[[int], None]:
        """The replay's progress: the bar, and every ``objective.report_every`` scans the
        run's error so far reported at step = the scans this trial has replayed (the same
        runs in the same order: the same steps in every trial)."""
        every, offset = self.in_run(), replayed[0]

        def progress(done: int) -> None:
            tick(done)
            replayed[0] = offset + done
            if not every or done % every or done >= len(seq.stamps_ns):
                return
            value = self.evaluator.partial(seq)
            if value is not None:
                trial.report(value, offset + done)
                if trial.should_prune():
                    raise optuna.TrialPruned(f'pruned at scan {done} of {seq.name}')
        return progress

    def _report(self, trial: optuna.Trial, value: float, replayed: int, index: int,
                name: str) -> None:
        """A run's score to the pruner; step: the run, or the scans replayed so far."""
        if self.cfg.objective.multi_objective:
            return
        trial.report(value, replayed if self.in_run() else index)
        if trial.should_prune():
            raise optuna.TrialPruned(f'pruned after {name}')

    def finished_runs(self, trial: optuna.Trial, values: dict) -> dict[str, float]:
        """With ``study.reuse_interrupted_runs``: the scores of the runs that trials of the
        same values, cut short by a signal, had finished (none for a multi-objective or
        rate-constrained study, which needs each run's time too)."""
        obj = self.cfg.objective
        if not self.cfg.study.reuse_interrupted_runs or obj.multi_objective or \
                obj.min_scans_per_s:
            return {}
        finished: dict[str, float] = {}
        for earlier in trial.study.get_trials(deepcopy=False,
                                              states=(optuna.trial.TrialState.FAIL,)):
            if earlier.user_attrs.get(FAIL_REASON) == INTERRUPTED and earlier.params == values:
                finished.update({key[len(SEQ_PREFIX):]: value
                                 for key, value in earlier.user_attrs.items()
                                 if key.startswith(SEQ_PREFIX)})
        names = {seq.name for seq in self.data.train}
        finished = {name: value for name, value in finished.items() if name in names}
        if finished:
            trial.set_user_attr(REUSED, len(finished))
            LOG.info('  trial %d takes the %d runs an interrupted trial of the same values '
                     'finished', trial.number, len(finished))
        return finished

    def __call__(self, trial: optuna.Trial) -> float | tuple[float, float]:
        trial.set_user_attr(WORKER, worker_id())
        values = suggest(trial, self.cfg.parameters)
        obj = self.cfg.objective
        replayed = [0]  # scans replayed in this trial, kept as the attribute SCANS
        finished = self.finished_runs(trial, values)
        try:
            scores, values_of = [], {}
            for index in self.order(trial):
                seq = self.data.train[index]
                if seq.name in finished:
                    values_of[seq.name] = finished[seq.name]
                    trial.set_user_attr(seq_attr(seq.name), finished[seq.name])
                    replayed[0] += len(seq.stamps_ns)
                    self._report(trial, finished[seq.name], replayed[0], index, seq.name)
                    continue
                with scan_bar(len(seq.stamps_ns), f'{trial_name(trial)} {seq.name}',
                              self.eta) as tick:
                    score = self.evaluator.score(seq, values,
                                                 self._looks(trial, seq, replayed, tick))
                scores.append(score)
                values_of[seq.name] = score.value
                self.on_run(trial.number, seq, score)
                trial.set_user_attr(seq_attr(seq.name), score.value)
                LOG.info('  trial %d  %-28s %s = %.4f  (%.1f s, %.1f ms/scan)', trial.number,
                         seq.name, obj.metric, score.value, score.wall_s,
                         1e3 * score.mean_scan_s)
                self._report(trial, score.value, replayed[0], index, seq.name)
            if scores:
                scan_s = sum(s.mean_scan_s for s in scores) / len(scores)
                trial.set_user_attr(MEAN_SCAN_MS, 1e3 * scan_s)
                if obj.min_scans_per_s:
                    trial.set_user_attr(SCAN_RATE_VIOLATION,
                                        scan_s - 1.0 / obj.min_scans_per_s)
            value = combine(list(values_of.values()), self.rule)
            if not np.isfinite(value):
                raise MetricError(f'the objective ({obj.aggregate} of the runs) is {value}')
            return (value, 1e3 * scan_s) if obj.multi_objective else value
        except LidartuneError as err:
            trial.set_user_attr(FAIL_REASON, str(err))
            LOG.warning('  trial %d FAIL: %s', trial.number, err)
            raise
        except optuna.TrialPruned:
            raise
        except Exception as err:  # noqa: BLE001 - a bug of ours: FAIL with the reason, counted
            reason = f'internal error: {type(err).__name__}: {err}'
            trial.set_user_attr(FAIL_REASON, reason)
            LOG.exception('  trial %d FAIL: %s', trial.number, reason)
            raise LidartuneError(reason) from err
        except KeyboardInterrupt:
            trial.set_user_attr(FAIL_REASON, INTERRUPTED)
            raise
        finally:
            trial.set_user_attr(SCANS, replayed[0])


def aggregate(values: list[float], how: str, k: float = 1.0) -> float:
    """``mean`` (the paper), ``max``, ``mean+k*std`` or ``gmean`` over sequences and copies.

    ``gmean`` (geometric mean) weighs every sequence by its relative change, so one sequence
    with a large error (a failing highway run) does not outweigh the others.
    """
    return combine(values, aggregate_rule(how, k))


def combine(values: list[float], rule: tuple[str, float]) -> float:
    """``values`` combined by a parsed ``objective.aggregate`` (:func:`aggregate_rule`)."""
    kind, factor = rule
    if kind == 'max':
        return float(np.max(values))
    if kind == 'gmean':
        return float(np.exp(np.mean(np.log(np.maximum(values, 1e-12)))))
    return float(np.mean(values) + factor * np.std(values))


def trial_name(trial: optuna.Trial | optuna.trial.FrozenTrial) -> str:
    return f'trial {trial.number}' + (' (baseline)' if trial.user_attrs.get(BASELINE) else '')
