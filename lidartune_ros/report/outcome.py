"""What a study's final evaluation found, for the outputs to be written from."""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.data.trajectory import Trajectory
    from lidartune_ros.report.outputs import Row


@dataclass(frozen=True)
class Outcome:
    """What the final evaluation found: a table row per sequence (baseline and best values),
    why a run failed, and the trajectories by label (``gt``, ``baseline``, ``best``) and
    sequence. ``evaluated`` False: the train rows are the trials' own scores (interrupted)."""

    rows: Sequence['Row']
    failures: Mapping[str, str] = field(default_factory=dict)
    trajectories: Mapping[str, Mapping[str, 'Trajectory']] = field(default_factory=dict)
    evaluated: bool = True
