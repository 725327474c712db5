"""When a study stops instead of running every trial into the same failure (pure)."""

import re
from collections.abc import Sequence

from optuna.trial import FrozenTrial, TrialState

from lidartune_ros.study_attrs import BASELINE, FAIL_REASON

INTERRUPTED = 'interrupted'


def _failed_by_us(trial: FrozenTrial) -> bool:
    """FAIL with a reason of ours; not a dead worker's stale trial, not a Ctrl-C."""
    return (trial.state == TrialState.FAIL
            and trial.user_attrs.get(FAIL_REASON, INTERRUPTED) != INTERRUPTED)


def _kind(reason: str) -> str:
    """A fail reason with its numbers blanked: "jump of 23.1 m" and "of 40 m" are alike."""
    return re.sub(r'\d+(\.\d+)?(e[-+]?\d+)?', '#', reason)


def why_stop(trials: Sequence[FrozenTrial], max_consecutive_fails: int) -> str | None:
    """Why the study should stop now, or None.

    It stops when the baseline (the node's own values, trial 0) failed, and when the last
    ``max_consecutive_fails`` finished trials (0 = never) all failed for the same reason.
    """
    for trial in trials:
        if trial.user_attrs.get(BASELINE) and _failed_by_us(trial):
            return (f'the baseline (trial {trial.number}, the node\'s own parameters) failed: '
                    f'{trial.user_attrs[FAIL_REASON]}; every trial would fail the same way, '
                    f'fix that first')
    if max_consecutive_fails < 1:
        return None
    finished = sorted((t for t in trials if t.datetime_complete is not None
                       and (t.state in (TrialState.COMPLETE, TrialState.PRUNED)
                            or _failed_by_us(t))),
                      key=lambda t: t.datetime_complete)
    last = finished[-max_consecutive_fails:]
    if (len(last) == max_consecutive_fails and all(_failed_by_us(t) for t in last)
            and len({_kind(t.user_attrs[FAIL_REASON]) for t in last}) == 1):
        return (f'{len(last)} trials in a row failed the same way '
                f'(study.max_consecutive_fails = {max_consecutive_fails}): '
                f'{last[-1].user_attrs[FAIL_REASON]}')
    return None
