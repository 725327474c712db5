"""The study loop without ROS: a stand-in evaluator with a known optimum drives Tuner.

Pruning stops a trial's replay early, Wilcoxon gets a shuffled order per trial, robust
aggregates, multi-objective Pareto fronts and the scan-rate constraint.
"""

import json
import re
from types import SimpleNamespace

import numpy as np
import optuna
import pytest

from lidartune_ros.config import parse_config
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import ConfigError
from lidartune_ros.metrics import MetricResult
from lidartune_ros.ros.target import ParamInfo
from lidartune_ros.tuning.dataset import Data
from lidartune_ros.tuning.evaluator import SequenceScore
from lidartune_ros.tuning.objective import aggregate
from lidartune_ros.tuning.study import Tuner

from conftest import first_fast


class FakeEvaluator:
    """Scores ``(x - 2)^2 + run offset``; processing time grows with x."""

    def __init__(self) -> None:
        self.target = SimpleNamespace(
            name='/fake', describe=lambda: {'x': ParamInfo('x', 'double', 1.0, low=0, high=4)})
        self.calls: list[tuple[float, str]] = []

    def describe(self) -> dict:
        return self.target.describe()

    def score(self, seq, values, progress=lambda done: None) -> SequenceScore:
        self.calls.append((values['x'], seq.name))
        self.x = values['x']
        for done in range(1, len(getattr(seq, 'stamps_ns', ())) + 1):
            self.done = done
            progress(done)
        value = (values['x'] - 2.0) ** 2 + seq.offset
        traj = Trajectory(np.arange(2), np.tile(np.eye(4), (2, 1, 1)))
        return SequenceScore(seq.name, value, MetricResult('rpe', value, 'm', 2, 0), traj, 0,
                             0.01 * values['x'], 0.0)

    def partial(self, seq) -> float | None:
        """The error so far: the run's, once 4 scans are in."""
        return (self.x - 2.0) ** 2 + seq.offset if self.done >= 4 else None


def _tuner(tmp_path, n_runs: int = 6, scans: int = 2, **study_or_objective,
           ) -> tuple[Tuner, FakeEvaluator]:
    study = {'name': 'fake', 'n_trials': 12, 'sampler': {'type': 'random', 'seed': 3}}
    objective = {'metric': 'rpe'}
    for key, value in study_or_objective.items():
        (study if key in ('pruner', 'n_trials', 'sampler', 'warm_start', 'warm_start_k',
                          'reuse_interrupted_runs')
         else objective)[key] = value
    cfg = parse_config({'study': study, 'objective': objective, 'data': {'train': ['x']},
                        'parameters': {'x': {'type': 'float', 'low': 0.0, 'high': 4.0}}})
    runs = [SimpleNamespace(name=f'run{i}', offset=0.1 * i, gt=None,
                            stamps_ns=np.arange(scans) + i,
                            clouds=(np.zeros(3),)) for i in range(n_runs)]
    evaluator = FakeEvaluator()
    tuner = Tuner(cfg, evaluator, Data(runs, runs[:1], []), tmp_path,
                  f'sqlite:///{tmp_path / "s.db"}', 'fake')
    return tuner, evaluator


def test_baseline_first_then_exactly_n_trials(tmp_path):
    tuner, evaluator = _tuner(tmp_path)
    tuner.run(12)
    trials = tuner.study.trials
    assert len(trials) == 12 and trials[0].params == {'x': 1.0}
    assert trials[0].value == pytest.approx(1.0 + np.mean([0.1 * i for i in range(6)]))
    tuner.run(12)  # resuming a full study runs nothing more
    assert len(tuner.study.trials) == 12 and len(evaluator.calls) == 12 * 6


@pytest.mark.slow
def test_median_pruner_stops_replay_of_bad_trials(tmp_path):
    tuner, evaluator = _tuner(tmp_path, pruner='median', n_trials=20)
    tuner.run(20)
    pruned = tuner.study.get_trials(states=(optuna.trial.TrialState.PRUNED,))
    assert pruned, 'no trial was pruned'
    for trial in pruned:
        runs = [name for x, name in evaluator.calls if x == trial.params['x']]
        assert len(runs) < 6  # the remaining runs were never replayed
        assert abs(trial.params['x'] - 2.0) > 0.3


@pytest.mark.parametrize('pruner', first_fast({'type': 'patience', 'factor': 1.5}, 'median',
                                               'successive_halving', 'hyperband'))
def test_with_report_every_a_bad_trial_stops_inside_its_first_run(tmp_path, pruner):
    tuner, evaluator = _tuner(tmp_path, n_runs=3, scans=20, pruner=pruner, n_trials=24,
                              report_every=5)
    tuner.run(24)
    trials = tuner.study.trials
    pruned = [t for t in trials if t.state == optuna.trial.TrialState.PRUNED]
    inside = [t for t in pruned if t.user_attrs['scans'] < 20]
    assert inside, 'no trial was pruned inside its first run'
    closest = min(trials, key=lambda t: abs(t.params['x'] - 2.0))
    assert closest.state == optuna.trial.TrialState.COMPLETE
    for trial in trials:  # steps: the scans replayed so far, the same in every trial
        steps = sorted(trial.intermediate_values)
        expected = [s for s in range(5, 61, 5) if s % 20] + [20, 40, 60]
        assert steps == sorted(expected)[:len(steps)]
        assert trial.user_attrs['scans'] == (60 if trial.state.name == 'COMPLETE'
                                             else steps[-1])


def test_a_warm_start_tries_the_best_of_an_earlier_study_after_the_baseline(tmp_path):
    for name in ('earlier', 'new', 'other'):
        (tmp_path / name).mkdir()
    earlier, _ = _tuner(tmp_path / 'earlier', n_trials=8)
    earlier.run(8)
    best = sorted((t for t in earlier.study.trials if t.number), key=lambda t: t.value)[:2]
    tuner, _ = _tuner(tmp_path / 'new', n_trials=4, warm_start=[str(tmp_path / 'earlier')],
                      warm_start_k=2)
    tuner.run(4)
    trials = tuner.study.trials
    assert trials[0].params == {'x': 1.0}
    assert [t.params for t in trials[1:3]] == [t.params for t in best]
    assert [t.user_attrs.get('warm_start') for t in trials] == [None, True, True, None]
    with pytest.raises(ConfigError, match=r'study.warm_start\[0\]: .*no study.json'):
        _tuner(tmp_path / 'other', warm_start=[str(tmp_path / 'nowhere')])


def test_wilcoxon_sees_runs_in_a_shuffled_order_per_trial(tmp_path):
    tuner, evaluator = _tuner(tmp_path, pruner='wilcoxon', n_trials=6)
    tuner.run(6)
    orders = {}
    for x, name in evaluator.calls:
        orders.setdefault(x, []).append(name)
    full = [tuple(o) for o in orders.values() if len(o) == 6]
    assert len(set(full)) > 1


def test_aggregates():
    values = [1.0, 2.0, 3.0, 6.0]
    assert aggregate(values, 'mean') == 3.0 and aggregate(values, 'max') == 6.0
    assert aggregate(values, 'mean+2*std') == pytest.approx(3.0 + 2 * np.std(values))
    assert aggregate(values, 'mean+k*std', k=0.5) == pytest.approx(3.0 + 0.5 * np.std(values))
    assert aggregate([1.0, 4.0, 16.0], 'gmean') == pytest.approx(4.0)
    # halving the small error counts as much as halving the large one
    assert aggregate([0.5, 40.0], 'gmean') == pytest.approx(aggregate([1.0, 20.0], 'gmean'))
    with pytest.raises(ConfigError, match='objective.aggregate'):
        parse_config({'data': {'train': ['x']}, 'objective': {'aggregate': 'median'}})


@pytest.mark.slow
def test_multi_objective_gives_a_pareto_front_and_cannot_be_pruned(tmp_path):
    tuner, _ = _tuner(tmp_path, multi_objective=True, n_trials=10)
    tuner.run(10)
    front = tuner.study.best_trials
    assert len(tuner.study.directions) == 2 and front
    errors = [t.values[0] for t in front]
    times = [t.values[1] for t in front]
    assert np.all(np.diff(errors) * np.diff(times) <= 0) or len(front) == 1
    text = tuner.finish().summary
    assert 'Pareto front' in text
    with pytest.raises(ConfigError, match='cannot prune multi-objective'):
        parse_config({'data': {'train': ['x']}, 'study': {'pruner': 'median'},
                      'objective': {'multi_objective': True}})


def test_scan_rate_constraint_marks_slow_trials_infeasible(tmp_path):
    tuner, _ = _tuner(tmp_path, min_scans_per_s=40.0, n_trials=8)  # <= 25 ms/scan: x <= 2.5
    tuner.run(8)
    for trial in tuner.study.trials:
        violation = trial.user_attrs['scan_rate_violation']
        assert (violation <= 0) == (trial.params['x'] <= 2.5)


def test_a_failed_final_evaluation_is_reported_not_fatal(tmp_path):
    """The best set may diverge on a test sequence it never saw: FAIL in the table, reason."""
    from lidartune_ros.errors import ReplayError
    tuner, evaluator = _tuner(tmp_path, n_trials=6)
    tuner.run(6)
    best_x = tuner.study.best_trial.params['x']
    unseen = SimpleNamespace(name='unseen', offset=0.0, gt=None)
    tuner.data = Data(tuner.data.train, tuner.data.train_raw, [unseen])
    score = evaluator.score

    def diverges_on_unseen(seq, values):
        if seq.name == 'unseen' and values['x'] == best_x:
            raise ReplayError('diverged: jump of 30.0 m between two scans')
        return score(seq, values)

    evaluator.score = diverges_on_unseen
    text = tuner.finish().summary
    assert '| unseen | test | 1.0000 | FAIL | n/a |' in text
    assert '| **mean** | test | 1.0000 | FAIL | n/a |' in text
    assert 'unseen (best): diverged: jump of 30.0 m' in text
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['rows'][-1] == ['unseen', 'test', 1.0, None]
    assert summary['failures'] == {'unseen (best)': 'diverged: jump of 30.0 m between two scans'}
    assert 'diverged: jump of 30.0 m' in (tmp_path / 'report.html').read_text()
    assert (tmp_path / 'trajectories' / 'unseen_baseline.tum').exists()
    assert not (tmp_path / 'trajectories' / 'unseen_best.tum').exists()


def test_a_chosen_trial_with_the_baseline_values_is_replayed_once(tmp_path):
    tuner, evaluator = _tuner(tmp_path, n_trials=1)
    tuner.run(1)  # the baseline only: it is the chosen trial
    calls = len(evaluator.calls)
    text = tuner.finish().summary
    assert evaluator.calls[calls:] == [(1.0, 'run0')]  # one replay, not one per label
    assert '| run0 | train | 1.0000 | 1.0000 | +0.0 % |' in text
    assert {p.name for p in (tmp_path / 'trajectories').iterdir()} >= {'run0_baseline.tum',
                                                                       'run0_best.tum'}


class NanEvaluator(FakeEvaluator):
    """Scores NaN away from the baseline: an objective that breaks down."""

    def score(self, seq, values, progress=lambda done: None) -> SequenceScore:
        score = super().score(seq, values)
        if values['x'] == 1.0:
            return score
        return SequenceScore(seq.name, float('nan'), score.result, score.trajectory, 0,
                             score.mean_scan_s, 0.0)


def test_a_nan_objective_fails_with_a_reason_and_counts(tmp_path):
    tuner, _ = _tuner(tmp_path, n_runs=1, n_trials=4)
    tuner.objective.evaluator = NanEvaluator()  # what the trials run
    tuner.run(4)  # returns: every FAIL counts toward n_trials
    trials = tuner.study.trials
    assert len(trials) == 4 and trials[0].state == optuna.trial.TrialState.COMPLETE
    assert all(t.state == optuna.trial.TrialState.FAIL for t in trials[1:])
    assert all(t.user_attrs['fail_reason'] == 'the objective (mean of the runs) is nan'
               for t in trials[1:])


def test_a_study_with_no_completed_trial_writes_no_best_params(tmp_path):
    from lidartune_ros.errors import StudyError
    tuner, _ = _tuner(tmp_path, n_runs=1)
    (tmp_path / 'best_params.yaml').write_text('old study: {}\n')
    with pytest.raises(StudyError, match='no trial completed'):
        tuner.finish()  # nothing ran
    assert not (tmp_path / 'best_params.yaml').exists()
    assert (tmp_path / 'trials.csv').is_file()


def test_a_rerun_with_other_data_or_objective_is_refused_unless_asked(tmp_path):
    tuner, _ = _tuner(tmp_path, n_runs=2, n_trials=2)
    tuner.run(2)
    again, _ = _tuner(tmp_path, n_runs=2, n_trials=2)  # the same definition: resumes
    assert again.study_name == 'fake' and len(again.study.trials) == 2
    with pytest.raises(ConfigError) as err:
        _tuner(tmp_path, n_runs=2, aggregate='max')
    message = str(err.value)
    assert message.startswith("study 'fake' in sqlite:///") and 'another definition' in message
    assert 'objective.aggregate: mean -> max' in message
    assert '--new-study' in message and '--force-resume' in message
    other_bag = SimpleNamespace(name='run0', offset=0.0, gt=None, stamps_ns=np.arange(2) + 7,
                                clouds=(np.zeros(3),))  # same name, other scans
    with pytest.raises(ConfigError, match=r'train\.run0: [0-9a-f]{16} -> [0-9a-f]{16}'):
        Tuner(again.cfg, again.evaluator, Data([other_bag], [other_bag], []), tmp_path,
              again.storage, 'fake')


def test_new_study_and_force_resume(tmp_path):
    from dataclasses import replace
    tuner, evaluator = _tuner(tmp_path, n_runs=1, n_trials=2)
    tuner.run(2)
    other = replace(tuner.cfg, objective=replace(tuner.cfg.objective, aggregate='max'))
    fresh = Tuner(other, evaluator, tuner.data, tmp_path, tuner.storage, 'fake', resume='new')
    assert fresh.study_name == 'fake-2' and not fresh.study.trials
    forced = Tuner(other, evaluator, tuner.data, tmp_path, tuner.storage, 'fake',
                   resume='force')
    assert forced.study_name == 'fake' and len(forced.study.trials) == 2
    assert forced.study.user_attrs['definition']['objective']['aggregate'] == 'max'


def test_interrupted_the_outputs_come_from_the_trials_without_replaying(tmp_path):
    """After Ctrl-C: best_params.yaml, summary.md and the report for the trials so far."""
    from lidartune_ros.report.outputs import INTERRUPTED
    from lidartune_ros.study_attrs import SUMMARY
    tuner, evaluator = _tuner(tmp_path, n_trials=6)
    tuner.run(6)
    calls = len(evaluator.calls)
    text = tuner.finish(evaluate=False).summary
    assert len(evaluator.calls) == calls  # nothing replayed
    base, best = tuner.study.trials[0], tuner.study.best_trial
    assert f'| run0 | train | {base.user_attrs["seq.run0"]:.4f} | ' \
           f'{best.user_attrs["seq.run0"]:.4f} |' in text
    assert INTERRUPTED in (tmp_path / 'summary.md').read_text()
    assert tuner.study.user_attrs[SUMMARY]['evaluated'] is False
    assert (tmp_path / 'best_params.yaml').is_file()
    assert INTERRUPTED in (tmp_path / 'report.html').read_text()


def test_the_study_names_its_objective_and_says_where_it_is(tmp_path):
    tuner, _ = _tuner(tmp_path)
    assert tuner.study.metric_names == ['rpe [m]']
    assert {k: tuner.study.user_attrs[k] for k in ('metric', 'unit', 'target_node')} == \
        {'metric': 'rpe', 'unit': 'm', 'target_node': '/fake'}
    ref = json.loads((tmp_path / 'study.json').read_text())
    assert ref == {'study': 'fake', 'storage': f'sqlite:///{tmp_path / "s.db"}'}


@pytest.mark.parametrize('sampler', first_fast('tpe', 'random'))
def test_one_seed_gives_the_same_parameters_twice(tmp_path, sampler):
    """A single worker: the seed alone fixes the sequence of parameter sets."""
    runs = []
    for run in ('a', 'b'):
        (tmp_path / run).mkdir()
        tuner, _ = _tuner(tmp_path / run, n_trials=14,
                          sampler={'type': sampler, 'seed': 7})
        tuner.run(14)
        runs.append([t.params['x'] for t in tuner.study.trials])
    assert runs[0] == runs[1] and len(set(runs[0])) == 14


def _leaves(cls, prefix: str = '') -> list[str]:
    """Every key of the config schema, dotted: ``study.sampler.seed``, ``target.command``."""
    import dataclasses
    import typing
    out = []
    for f in dataclasses.fields(cls):
        hint = typing.get_type_hints(cls)[f.name]
        hint = next((h for h in typing.get_args(hint) if dataclasses.is_dataclass(h)), hint)
        key = f'{prefix}{f.name}'
        out += _leaves(hint, f'{key}.') if dataclasses.is_dataclass(hint) else [key]
    return out


def test_every_config_key_is_in_the_definition_or_said_not_to_change_a_value():
    from lidartune_ros.config import TunerConfig
    from lidartune_ros.tuning.definition import UNRECORDED, study_definition
    cfg = parse_config({'data': {'train': ['x']}, 'replay': {'clock': True},
                        'parameters': {'x': {'type': 'float', 'low': 0.0, 'high': 4.0}}})
    definition = study_definition(cfg, [], [])

    def recorded(key: str) -> bool:
        node = definition
        for part in key.split('.'):
            if not isinstance(node, dict) or part not in node:
                return False
            node = node[part]
        return True
    keys = _leaves(TunerConfig)
    assert len(keys) > 60 and 'target.command' in keys and 'study.sampler.type' in keys
    unplaced = [k for k in keys if not recorded(k)
                and not any(k == u or k.startswith(f'{u}.') for u in UNRECORDED)]
    assert unplaced == [], 'add them to the definition or to definition.UNRECORDED'
    assert not any(recorded(u) for u in UNRECORDED if u != 'parameters')


def test_a_rerun_with_another_node_command_or_replay_is_refused(tmp_path):
    from dataclasses import replace
    tuner, evaluator = _tuner(tmp_path, n_runs=1, n_trials=2)
    tuner.run(2)
    cfg = tuner.cfg
    for other, change in [
            (replace(cfg, target=replace(cfg.target, command=['other-node'])),
             "target.command: [] -> ['other-node']"),
            (replace(cfg, replay=replace(cfg.replay, max_step_m=5.0)),
             'replay.max_step_m: 20.0 -> 5.0'),
            (replace(cfg, study=replace(cfg.study, sampler=replace(cfg.study.sampler,
                                                                   type='tpe'))),
             'study.sampler.type: random -> tpe')]:
        with pytest.raises(ConfigError, match=re.escape(change)):
            Tuner(other, evaluator, tuner.data, tmp_path, tuner.storage, 'fake')
    more = replace(cfg, study=replace(cfg.study, n_trials=20, workers=2, timeout_min=5.0))
    assert Tuner(more, evaluator, tuner.data, tmp_path, tuner.storage, 'fake').study_name == \
        'fake'  # what cannot change a trial's value resumes


@pytest.mark.parametrize('cut', first_fast(0, 1), ids=['baseline', 'warm start'])
def test_an_enqueued_trial_cut_short_by_a_signal_runs_again_on_resume(tmp_path, cut):
    """The baseline and the warm-start trials are not the sampler's to draw again."""
    (tmp_path / 'earlier').mkdir()
    earlier, _ = _tuner(tmp_path / 'earlier', n_trials=8)
    earlier.run(8)
    tuner, evaluator = _tuner(tmp_path, n_runs=1, n_trials=4,
                              warm_start=[str(tmp_path / 'earlier')], warm_start_k=1)
    assert len(tuner.warm) == 1
    score = evaluator.score

    def interrupted_once(seq, values, progress=lambda done: None):
        if len(evaluator.calls) == cut:
            evaluator.calls.append(None)
            raise KeyboardInterrupt
        return score(seq, values, progress)
    evaluator.score = interrupted_once
    with pytest.raises(KeyboardInterrupt):
        tuner.run(4)
    again, _ = _tuner(tmp_path, n_runs=1, n_trials=4,
                      warm_start=[str(tmp_path / 'earlier')], warm_start_k=1)
    again.run(4)
    trials = again.study.trials
    kinds = ['baseline' if t.user_attrs.get('baseline') else
             'warm' if t.user_attrs.get('warm_start') else 'sampled' for t in trials]
    done = [k for k, t in zip(kinds, trials) if t.state == optuna.trial.TrialState.COMPLETE]
    assert done.count('baseline') == 1 and done.count('warm') == 1, kinds
    assert trials[cut].user_attrs['fail_reason'] == 'interrupted'
    assert sum(t.state == optuna.trial.TrialState.COMPLETE for t in trials) == 4


def test_a_signal_while_a_result_is_told_keeps_the_result_and_stops(tmp_path):
    """Ctrl-C landing in the storage's commit of a trial's value: the trial stays COMPLETE,
    the interrupt goes on (not an UpdateFinishedTrialError about the told trial)."""
    tuner, _ = _tuner(tmp_path, n_trials=3)
    tell = tuner.study.tell

    def told_then_interrupted(*args, **kwargs):
        tell(*args, **kwargs)
        raise KeyboardInterrupt
    tuner.study.tell = told_then_interrupted
    with pytest.raises(KeyboardInterrupt):
        tuner.run(3)
    trials = tuner.study.trials
    assert [t.state for t in trials] == [optuna.trial.TrialState.COMPLETE]
    assert 'fail_reason' not in trials[0].user_attrs


@pytest.mark.parametrize('reuse', first_fast(True, False))
def test_a_trial_drawn_again_after_a_signal_takes_the_runs_it_had_finished(tmp_path, reuse):
    """``study.reuse_interrupted_runs``: trial 1, cut short in its fourth run, is drawn
    again on resume and replays only the runs it had not finished; its value is the one an
    uninterrupted study gives. Without it, every run is replayed again."""
    (tmp_path / 'whole').mkdir()
    whole, _ = _tuner(tmp_path / 'whole', n_trials=3)
    whole.run(3)
    tuner, evaluator = _tuner(tmp_path, n_trials=3, reuse_interrupted_runs=reuse)
    score = evaluator.score

    def cut_in_trial_1(seq, values, progress=lambda done: None):
        if len(evaluator.calls) == 6 + 3:  # the baseline's 6 runs, then 3 of trial 1's
            raise KeyboardInterrupt
        return score(seq, values, progress)
    evaluator.score = cut_in_trial_1
    with pytest.raises(KeyboardInterrupt):
        tuner.run(3)
    again, evaluator = _tuner(tmp_path, n_trials=3, reuse_interrupted_runs=reuse)
    again.run(3)
    done = [t for t in again.study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert [(t.params, t.value) for t in done] == [(t.params, t.value) for t in whole.study.trials]
    redrawn = done[1]
    assert redrawn.params == whole.study.trials[1].params
    replayed = [name for x, name in evaluator.calls if x == redrawn.params['x']]
    assert replayed == (['run3', 'run4', 'run5'] if reuse else
                        [f'run{i}' for i in range(6)])
    assert redrawn.user_attrs.get('reused_runs') == (3 if reuse else None)
