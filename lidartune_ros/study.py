"""The tuning loop: sequences -> augmentation -> target node -> metric -> Optuna study."""

import logging
import signal
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna

from lidartune_ros import report
from lidartune_ros.augment import augmented_copies
from lidartune_ros.bag import GroundTruthSource, read_sequence
from lidartune_ros.config import TunerConfig
from lidartune_ros.errors import ConfigError, LidartuneError
from lidartune_ros.objective import Evaluator, SequenceScore, aggregate
from lidartune_ros.sequence import Sequence
from lidartune_ros.space import baseline, check_against_node, suggest
from lidartune_ros.storage import open_study

LOG = logging.getLogger('lidartune')
FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED,
            optuna.trial.TrialState.FAIL)


@dataclass(frozen=True)
class Data:
    train: list[Sequence]      # training sequences plus their augmented copies
    train_raw: list[Sequence]  # training sequences as recorded
    test: list[Sequence]


def load_data(cfg: TunerConfig) -> Data:
    """Read every sequence of the config and make the augmented copies."""
    gt_cfg = cfg.data.ground_truth
    source = None if cfg.objective.metric == 'drift' else GroundTruthSource(
        topic=None if gt_cfg.file else gt_cfg.topic,
        file=cfg.resolve(gt_cfg.file) if gt_cfg.file else None, format=gt_cfg.format,
        times=cfg.resolve(gt_cfg.times) if gt_cfg.times else None)

    def read(paths: list[str]) -> list[Sequence]:
        return [read_sequence(cfg.resolve(p), cfg.data.cloud_topic, source) for p in paths]

    train_raw, test = read(cfg.data.train), read(cfg.data.test)
    names = [s.name for s in train_raw + test]
    if len(set(names)) != len(names):
        raise ConfigError(f'data: sequence names must be unique, got {names}')
    train = list(train_raw)
    for seq in train_raw:
        train += augmented_copies(seq, cfg.augmentation)
    return Data(train, train_raw, test)


@contextmanager
def sigterm_as_interrupt():
    """Turn SIGTERM into KeyboardInterrupt, so both stop the study cleanly."""
    def handler(_sig, _frame):
        raise KeyboardInterrupt
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class Tuner:
    """Owns the study and the evaluator; ``run`` tunes, ``finish`` writes the outputs."""

    def __init__(self, cfg: TunerConfig, evaluator: Evaluator, data: Data, out: Path,
                 storage: str, study_name: str) -> None:
        self.cfg, self.evaluator, self.data, self.out = cfg, evaluator, data, out
        self.storage, self.study_name = storage, study_name
        self.node_info = evaluator.target.describe()
        check_against_node(cfg.parameters, cfg.fixed, self.node_info, evaluator.target.name)
        self.baseline = baseline(cfg.parameters, self.node_info)
        self.study = open_study(storage, study_name, cfg.study.sampler)
        if not self.study.trials:
            self.study.enqueue_trial(self.baseline, user_attrs={'baseline': True})

    # -- the trial ----------------------------------------------------------------------
    def objective(self, trial: optuna.Trial) -> float:
        values = suggest(trial, self.cfg.parameters)
        try:
            scores = []
            for step, seq in enumerate(self.data.train):
                score = self.evaluator.score(seq, values)
                scores.append(score)
                trial.set_user_attr(f'seq.{seq.name}', score.value)
                trial.report(score.value, step)
                LOG.info('  trial %d  %-28s %s = %.4f  (%.1f s, %.1f ms/scan)', trial.number,
                         seq.name, self.cfg.objective.metric, score.value, score.wall_s,
                         1e3 * score.mean_scan_s)
                if trial.should_prune():
                    raise optuna.TrialPruned(f'pruned after {seq.name}')
            trial.set_user_attr('mean_scan_ms',
                                1e3 * sum(s.mean_scan_s for s in scores) / len(scores))
            return aggregate([s.value for s in scores], self.cfg.objective.aggregate)
        except LidartuneError as err:
            trial.set_user_attr('fail_reason', str(err))
            LOG.warning('  trial %d FAIL: %s', trial.number, err)
            raise
        except KeyboardInterrupt:
            trial.set_user_attr('fail_reason', 'interrupted')
            raise

    def _log_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        best = _best_value(study)
        value = 'n/a' if trial.value is None else f'{trial.value:.4f}'
        best_txt = 'n/a' if best is None else f'{best:.4f}'
        LOG.info('trial %d %s value=%s best=%s  [%d/%d]', trial.number, trial.state.name,
                 value, best_txt, _n_finished(study), self.cfg.study.n_trials)

    def run(self, n_trials: int) -> None:
        """Run until the study holds ``n_trials`` finished trials (resumes a study)."""
        remaining = n_trials - _n_finished(self.study)
        if remaining <= 0:
            LOG.info('study %s already has %d finished trials', self.study_name,
                     _n_finished(self.study))
            return
        with sigterm_as_interrupt():
            self.study.optimize(self.objective, n_trials=remaining, catch=(LidartuneError,),
                                callbacks=[self._log_trial])

    # -- outputs ------------------------------------------------------------------------
    def evaluate_split(self, values: dict[str, Any], sequences: list[Sequence],
                       ) -> list[SequenceScore]:
        return [self.evaluator.score(seq, values) for seq in sequences]

    def finish(self) -> str | None:
        """Write best_params.yaml, trials.csv, summary.md and trajectories; return the table."""
        self.out.mkdir(parents=True, exist_ok=True)
        report.write_trials_csv(self.out / 'trials.csv', self.study)
        if _best_value(self.study) is None:
            LOG.warning('no trial completed: no best parameters to write')
            return None
        best = dict(self.study.best_params)
        report.write_best_params(self.out / 'best_params.yaml', self.evaluator.target.name,
                                 {**self.cfg.fixed, **best})
        rows = []
        for split, seqs in (('train', self.data.train_raw), ('test', self.data.test)):
            if not seqs:
                continue
            base_scores = self.evaluate_split(self.baseline, seqs)
            best_scores = self.evaluate_split(best, seqs)
            report.write_trajectories(self.out, 'baseline', base_scores)
            report.write_trajectories(self.out, 'best', best_scores)
            rows += [(b.name, split, b.value, t.value) for b, t in zip(base_scores, best_scores)]
        unit = '%' if self.cfg.objective.metric == 'kitti' else 'm'
        return report.write_summary(self.out, self.study, self.cfg.objective.metric, unit, rows)


def _n_finished(study: optuna.Study) -> int:
    return len(study.get_trials(deepcopy=False, states=FINISHED))


def _best_value(study: optuna.Study) -> float | None:
    try:
        return study.best_value
    except ValueError:
        return None
