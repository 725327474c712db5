"""Every output of a finished (or interrupted) study, written from what the study found."""

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import optuna

from lidartune_ros.errors import StudyError
from lidartune_ros.report.outcome import Outcome
from lidartune_ros.report.outputs import (
    best_trial,
    write_best_params,
    write_summary,
    write_summary_json,
    write_trajectories,
    write_trials_csv,
)
from lidartune_ros.study_attrs import SUMMARY


def chosen_trial(out: Path, study: optuna.Study) -> optuna.trial.FrozenTrial:
    """The best trial; with none completed, ``trials.csv`` (each trial's fail_reason) is
    written, an older study's ``best_params.yaml`` removed, and StudyError raised."""
    chosen = best_trial(study)
    if chosen is None:
        out.mkdir(parents=True, exist_ok=True)
        write_trials_csv(out / 'trials.csv', study)
        (out / 'best_params.yaml').unlink(missing_ok=True)  # would pass for this study's
        raise StudyError('no trial completed, so there are no best parameters: '
                         f'{out / "trials.csv"} has each trial\'s fail_reason')
    return chosen


def write_outputs(out: Path, study: optuna.Study, chosen: optuna.trial.FrozenTrial,
                  node: str, params: Mapping[str, Any], metric: str, unit: str,
                  outcome: Outcome) -> str:
    """trials.csv, best_params.yaml (``params``, for ``node``), trajectories/, summary.json
    (and the study's copy), summary.md and report.html; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    write_trials_csv(out / 'trials.csv', study)
    write_best_params(out / 'best_params.yaml', node, params)
    for label, trajectories in outcome.trajectories.items():
        write_trajectories(out, label, trajectories)
    summary = write_summary_json(out, study.study_name, metric, unit, outcome.rows,
                                 outcome.failures, outcome.evaluated)
    study.set_user_attr(SUMMARY, summary)
    table = write_summary(out, study, chosen, metric, unit, outcome.rows, outcome.failures,
                          outcome.evaluated)
    from lidartune_ros.report.html import write_report  # matplotlib: 1 s a tuner's start
    write_report(out, study)
    return table
