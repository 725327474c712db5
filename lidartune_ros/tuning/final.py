"""The final evaluation: the baseline and the chosen trial on every train and test sequence
(or, for a study stopped early, what the trials themselves scored)."""

import logging
from typing import TYPE_CHECKING, Any

import optuna

from lidartune_ros.errors import LidartuneError
from lidartune_ros.report.outcome import Outcome
from lidartune_ros.study_attrs import BASELINE, seq_attr

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.data.sequence import Sequence
    from lidartune_ros.data.trajectory import Trajectory
    from lidartune_ros.tuning.dataset import Data
    from lidartune_ros.tuning.evaluator import Evaluator, SequenceScore

LOG = logging.getLogger('lidartune')


def evaluate_split(evaluator: 'Evaluator', values: dict[str, Any], sequences: list['Sequence'],
                   ) -> list['SequenceScore | LidartuneError']:
    """Each sequence's score with ``values``, or what ended its run (diverged, ...)."""
    results: list[SequenceScore | LidartuneError] = []
    for seq in sequences:
        try:
            results.append(evaluator.score(seq, values))
        except LidartuneError as err:
            results.append(err)
    return results


def evaluated(evaluator: 'Evaluator', data: 'Data', baseline: dict[str, Any],
              chosen: optuna.trial.FrozenTrial) -> Outcome:
    """Baseline and ``chosen`` replayed on every train (un-augmented) and test sequence;
    once, when ``chosen`` has the baseline's values."""
    best = dict(chosen.params)
    rows, failures = [], {}
    trajectories: dict[str, dict[str, Trajectory]] = {'gt': ground_truth(data),
                                                      'baseline': {}, 'best': {}}
    for split, seqs in (('train', data.train_raw), ('test', data.test)):
        scores = {'baseline': evaluate_split(evaluator, baseline, seqs)}
        scores['best'] = (scores['baseline'] if best == baseline
                          else evaluate_split(evaluator, best, seqs))
        for label, results in scores.items():
            for seq, result in zip(seqs, results):
                if isinstance(result, LidartuneError):
                    LOG.warning('%s with the %s parameters: %s', seq.name, label, result)
                    failures[f'{seq.name} ({label})'] = str(result)
                else:
                    trajectories[label][seq.name] = result.trajectory
        rows += [(seq.name, split, _value(b), _value(t))
                 for seq, b, t in zip(seqs, scores['baseline'], scores['best'])]
    return Outcome(rows, failures, trajectories)


def scored(study: optuna.Study, data: 'Data', chosen: optuna.trial.FrozenTrial) -> Outcome:
    """Train rows from what the baseline trial and ``chosen`` scored (no replay)."""
    base = next((t for t in study.get_trials(deepcopy=False) if t.user_attrs.get(BASELINE)),
                None)

    def score(trial: optuna.trial.FrozenTrial | None, name: str) -> float | None:
        return None if trial is None else trial.user_attrs.get(seq_attr(name))
    rows = [(seq.name, 'train', score(base, seq.name), score(chosen, seq.name))
            for seq in data.train_raw]
    return Outcome(rows, trajectories={'gt': ground_truth(data)}, evaluated=False)


def ground_truth(data: 'Data') -> dict[str, 'Trajectory']:
    return {seq.name: seq.gt for seq in [*data.train_raw, *data.test] if seq.gt is not None}


def _value(result: 'SequenceScore | LidartuneError') -> float | None:
    return None if isinstance(result, LidartuneError) else result.value
