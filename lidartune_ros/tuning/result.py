"""What a finished (or stopped) study gives back to its caller."""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lidartune_ros.report.outputs import Row


@dataclass(frozen=True)
class StudyResult:
    """The study ``study`` with its outputs in ``out``: the best trial's number and
    parameters (``fixed`` included, in the node's types), a row per sequence (name, split,
    baseline and tuned value; None where the run failed, ``failures`` says why) and
    summary.md's table. ``evaluated`` False: no final replay, the train rows are the trials'
    own scores (stopped early); ``complete``: the study holds its ``n_trials`` trials."""

    study: str
    out: Path
    best_trial: int | None = None
    best_params: Mapping[str, Any] = field(default_factory=dict)
    rows: Sequence[Row] = ()
    failures: Mapping[str, str] = field(default_factory=dict)
    summary: str = ''
    evaluated: bool = False
    complete: bool = False
    interrupted: bool = False

    def improvement(self, split: str) -> float | None:
        """The mean relative change of ``split``'s rows (tuned / baseline - 1), or None
        when no row of it has both values."""
        changes = [best / base - 1.0 for _, s, base, best in self.rows
                   if s == split and base and best is not None]
        return sum(changes) / len(changes) if changes else None
