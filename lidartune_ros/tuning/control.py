"""How the outside world watches and steers a running study: the tuner node's ROS side,
or nothing."""

from typing import TYPE_CHECKING, Protocol

import optuna

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.data.sequence import Sequence
    from lidartune_ros.tuning.evaluator import SequenceScore
    from lidartune_ros.tuning.study import Tuner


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
