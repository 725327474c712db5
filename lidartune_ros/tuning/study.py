"""The tuning loop: ask a trial, run the objective, tell the study; then the final
evaluation and the outputs."""

import contextlib
import logging
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import optuna
import yaml

from lidartune_ros.atomic import write_atomic
from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.errors import ConfigError, LidartuneError, StudyError
from lidartune_ros.metrics import metric_for, unit_of
from lidartune_ros.ports import as_declared
from lidartune_ros.report import outputs as report
from lidartune_ros.report.write import chosen_trial, write_outputs
from lidartune_ros.storage_url import mask_url
from lidartune_ros.study_attrs import BASELINE, FAIL_REASON, WARM_START
from lidartune_ros.tuning import final
from lidartune_ros.tuning.definition import study_definition
from lidartune_ros.tuning.evaluator import Evaluator
from lidartune_ros.tuning.objective import Objective, trial_name
from lidartune_ros.tuning.result import StudyResult
from lidartune_ros.tuning.search import make_sampler, trial_seed
from lidartune_ros.tuning.space import (
    baseline,
    check_against_node,
    infer_space,
    space_table,
    space_yaml,
)
from lidartune_ros.tuning.stop_rules import INTERRUPTED, why_stop
from lidartune_ros.tuning.storage import open_study
from lidartune_ros.tuning.warm_start import warm_start
from lidartune_ros.tuning.workers import TrialGate, counted_trials, heartbeat, run_shared

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.data.sequence import Sequence
    from lidartune_ros.tuning.dataset import Data
    from lidartune_ros.tuning.evaluator import SequenceScore

LOG = logging.getLogger('lidartune')


class Control(Protocol):
    """Hooks the loop calls; ``hold`` pauses it or stops it."""

    def started(self, tuner: 'Tuner') -> None:
        """The study is open, no trial run yet."""

    def stopped(self, finished: bool) -> None:
        """The loop is over: ``finished``, or interrupted."""

    def run_finished(self, trial: int, seq: 'Sequence', score: 'SequenceScore') -> None:
        """Trial ``trial`` has run ``seq`` (an augmented copy or a recording)."""

    def trial_finished(self, study: optuna.Study, trial: optuna.trial.FrozenTrial,
                       best: optuna.trial.FrozenTrial | None) -> None: ...

    def hold(self) -> bool:
        """Block while paused; return True when the study should stop."""


class NoControl:
    """Nobody watching: the study runs to its end."""

    def started(self, tuner) -> None:
        pass

    def stopped(self, finished: bool) -> None:
        pass

    def run_finished(self, trial, seq, score) -> None:
        pass

    def trial_finished(self, study, trial, best) -> None:
        pass

    def hold(self) -> bool:
        return False


class Tuner:
    """Owns the study and the evaluator; ``run`` tunes, ``finish`` evaluates the best trial
    and has the outputs written."""

    def __init__(self, cfg: TunerConfig, evaluator: Evaluator, data: 'Data', out: Path,
                 storage: str, study_name: str, control: Control | None = None,
                 resume: str = 'check', writes_outputs: bool = True) -> None:
        self.cfg, self.evaluator, self.data, self.out = cfg, evaluator, data, out
        self.writes_outputs = writes_outputs  # False in a pool worker: the main one writes
        self.control = control or NoControl()
        self.storage, self.study_name = storage, study_name
        self.node_info = evaluator.describe()
        if cfg.auto_space.enabled:
            cfg = self.cfg = replace(cfg, parameters=self._infer_space())
        check_against_node(cfg.parameters, cfg.fixed, self.node_info, evaluator.target.name)
        self.baseline = baseline(cfg.parameters, self.node_info)
        self.objective = Objective(cfg, evaluator, data, self.control.run_finished)
        self.warm = [p for p in warm_start(cfg.study.warm_start, cfg.study.warm_start_k,
                                           cfg.parameters, cfg.resolve) if p != self.baseline]
        obj = cfg.objective
        self.study = open_study(storage, study_name, cfg.study, 2 if obj.multi_objective else 1,
                                constrained=obj.min_scans_per_s > 0, resume=resume,
                                definition=study_definition(cfg, data.train_raw, data.test),
                                space=cfg.parameters)
        if self.study.study_name != study_name:
            LOG.warning('study %s holds another definition: this run is study %s (resume it '
                        'with --study %s)', study_name, self.study.study_name,
                        self.study.study_name)
        self.study_name = self.study.study_name
        report.label_study(self.study, obj.metric, unit_of(obj.metric), obj.multi_objective,
                           evaluator.target.name, getattr(metric_for(obj), 'lengths', ()),
                           steps='scans replayed' if self.objective.in_run() else 'training run')
        out.mkdir(parents=True, exist_ok=True)
        report.write_study_ref(out, self.study_name, mask_url(storage))

    def _infer_space(self) -> dict:
        auto = self.cfg.auto_space
        space, how = infer_space(self.node_info, auto.only, auto.exclude,
                                 self.evaluator.target.name, auto.full_range)
        space = {k: v for k, v in space.items() if k not in self.cfg.fixed}
        if not space:
            raise ConfigError(f'parameters: auto found nothing to tune on '
                              f'{self.evaluator.target.name}')
        LOG.info('search space inferred from %s (edit and reuse %s):\n%s',
                 self.evaluator.target.name, self.out / 'space.yaml', space_table(space, how))
        self.out.mkdir(parents=True, exist_ok=True)
        write_atomic(self.out / 'space.yaml', yaml.safe_dump(space_yaml(space), sort_keys=False))
        return space

    def _log_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        best = report.best_trial(study)
        value = 'n/a' if trial.values is None else '/'.join(f'{v:.4f}' for v in trial.values)
        best_txt = 'n/a' if best is None else f'{best.values[0]:.4f}'
        self._done_here += 1
        counted = counted_trials(study.get_trials(deepcopy=False))
        per_trial = (time.monotonic() - self._started) / self._done_here
        remaining = max(self.cfg.study.n_trials - counted, 0)
        eta = remaining * per_trial / self.cfg.study.workers
        self.objective.eta = f'study ETA {_duration(eta)}'
        LOG.info('%s %s value=%s best=%s  [%d/%d, ETA %s]  %s', trial_name(trial),
                 trial.state.name, value, best_txt, counted, self.cfg.study.n_trials,
                 _duration(eta), _params_text(trial.params))

    def run(self, n_trials: int, timeout_min: float = 0.0) -> None:
        """Run until the study holds ``n_trials`` trials, shared with any other worker; with
        ``timeout_min``, start no trial after that many minutes (the running one finishes)."""
        self._started, self._done_here = time.monotonic(), 0
        deadline = self._started + 60.0 * timeout_min if timeout_min else float('inf')
        gate = TrialGate(self.storage, self.study_name)
        with gate():
            for params, attrs in self._planned(self.study.get_trials(deepcopy=False)):
                self.study.enqueue_trial(params, user_attrs=attrs)
        run_shared(self.study, gate, n_trials, self._run_trial,
                   lambda: time.monotonic() >= deadline or self.control.hold(),
                   self._check, self._reseed)

    def _planned(self, trials: list[optuna.trial.FrozenTrial]) -> list[tuple[dict, dict]]:
        """The trials to enqueue: in a new study the node's own values (trial 0), then the
        best of earlier studies; in a resumed one those of them a signal cut short every
        time they ran (the sampler draws its own trials again, not these)."""
        planned = [(self.baseline, {BASELINE: True})] + [
            (params, {WARM_START: True}) for params in self.warm]
        if not trials:
            return planned

        def cut_short(params: dict, attrs: dict) -> bool:
            (kind,) = attrs
            runs = [t for t in trials if t.user_attrs.get(kind) and
                    (kind == BASELINE or t.params == params)]
            return bool(runs) and all(t.state == optuna.trial.TrialState.FAIL and
                                      t.user_attrs.get(FAIL_REASON) == INTERRUPTED
                                      for t in runs)
        return [(params, attrs) for params, attrs in planned if cut_short(params, attrs)]

    def complete(self) -> bool:
        """The study holds its ``n_trials`` trials, none of them still to run."""
        trials = self.study.get_trials(deepcopy=False)
        return counted_trials(trials) >= self.cfg.study.n_trials and not any(
            t.state in (optuna.trial.TrialState.WAITING, optuna.trial.TrialState.RUNNING)
            for t in trials)

    def _reseed(self, counted: int) -> None:
        """The sampler for the study's ``counted``-th trial, seeded by that count: a study
        stopped and resumed draws what it would have drawn in one go (a sampler's state is
        its random generator, which a new process would restart)."""
        self.study.sampler = make_sampler(
            replace(self.cfg.study.sampler, seed=trial_seed(self.cfg.study.sampler.seed, counted)),
            self.cfg.objective.min_scans_per_s > 0, self.cfg.parameters)

    def _check(self, trials: list[optuna.trial.FrozenTrial]) -> None:
        reason = why_stop(trials, self.cfg.study.max_consecutive_fails)
        if reason:
            if self.writes_outputs:  # each trial's fail_reason, for the user to read
                report.write_trials_csv(self.out / 'trials.csv', self.study)
            raise StudyError(reason)

    def _run_trial(self, trial: optuna.Trial) -> None:
        """One trial, told to the study as COMPLETE, PRUNED or FAIL (never a penalty)."""
        with heartbeat(self.study._storage, trial, self.storage):  # noqa: SLF001 - its storage
            try:
                frozen = self._tell(trial, self.objective(trial))
            except optuna.TrialPruned:
                frozen = self._tell(trial, state=optuna.trial.TrialState.PRUNED)
            except LidartuneError:
                frozen = self._tell(trial, state=optuna.trial.TrialState.FAIL)
            except KeyboardInterrupt:  # also one outside the objective, or while telling it
                with contextlib.suppress(optuna.exceptions.UpdateFinishedTrialError):
                    trial.set_user_attr(FAIL_REASON, INTERRUPTED)  # unless already told
                    self._tell(trial, state=optuna.trial.TrialState.FAIL)
                raise
        self._log_trial(self.study, frozen)
        self.control.trial_finished(self.study, frozen, report.best_trial(self.study))

    def _tell(self, trial: optuna.Trial, values: Any = None,
              state: optuna.trial.TrialState | None = None) -> optuna.trial.FrozenTrial:
        """Tell the study; a trial another worker already failed as stale stays as it is."""
        number = trial.number
        frozen = self.study.tell(trial, values, state=state, skip_if_finished=True)
        told = state or optuna.trial.TrialState.COMPLETE
        if frozen.state != told:
            LOG.warning('trial %d was failed as stale by another worker (its heartbeat '
                        'stopped) and retried: this result is dropped', number)
        return frozen

    # -- outputs ------------------------------------------------------------------------
    def ros_params(self, trial: optuna.trial.FrozenTrial) -> dict[str, Any]:
        """``fixed`` plus the trial's values, each in the type the node declares."""
        return {name: as_declared(value, getattr(self.node_info.get(name), 'type', None))
                for name, value in {**self.cfg.fixed, **trial.params}.items()}

    def finish(self, evaluate: bool = True) -> StudyResult:
        """Evaluate the best trial and write the outputs. ``evaluate`` False (stopped
        early): no replay, the trials' own train scores."""
        chosen = chosen_trial(self.out, self.study)
        if evaluate:
            LOG.info('final evaluation: the baseline and trial %d on %d train and %d test '
                     'sequences', chosen.number, len(self.data.train_raw), len(self.data.test))
        outcome = (final.evaluated(self.evaluator, self.data, self.baseline, chosen) if evaluate
                   else final.scored(self.study, self.data, chosen))
        params = self.ros_params(chosen)
        summary = write_outputs(self.out, self.study, chosen, self.evaluator.target.name,
                                params, self.cfg.objective.metric,
                                unit_of(self.cfg.objective.metric), outcome)
        return StudyResult(self.study_name, self.out, chosen.number, params, outcome.rows,
                           outcome.failures, summary, outcome.evaluated, self.complete())

def _params_text(params: dict[str, Any]) -> str:
    return ' '.join(f'{name}={value:.4g}' if isinstance(value, float) else f'{name}={value}'
                    for name, value in params.items())


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f'{hours}h{minutes:02d}m' if hours else f'{minutes}m{secs:02d}s'
