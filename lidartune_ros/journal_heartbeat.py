"""Optuna's journal file with heartbeats: a dead worker's trial is failed and retried, as on
an RDB storage."""

import fcntl
import time
from collections.abc import Callable
from pathlib import Path

import optuna
from optuna.exceptions import UpdateFinishedTrialError
from optuna.storages import JournalStorage
from optuna.storages._heartbeat import BaseHeartbeat
from optuna.storages.journal import JournalFileBackend
from optuna.trial import FrozenTrial, TrialState


class JournalWithHeartbeats(JournalStorage, BaseHeartbeat):
    """``JournalStorage`` on ``path`` whose running trials beat into ``PATH.heartbeats/``: a
    file a trial, its modification time the last beat, removed when the trial ends.

    Optuna's journal storage has no heartbeats (only ``RDBStorage`` implements them). They are
    kept beside the journal, not in it: a line every few seconds would grow the
    append-only file, which a campaign commits. One host only, as the journal file itself.

    Ending a trial is one step across processes (a file lock around read, check and write):
    Optuna's journal reports every FAIL as done, so two workers failing the same stale trial
    would both retry it.
    """

    def __init__(self, path: Path, interval_s: int, grace_s: int,
                 stale_callback: Callable[[optuna.Study, FrozenTrial], None] | None) -> None:
        super().__init__(JournalFileBackend(str(path)))
        self._beats = path.with_name(f'{path.name}.heartbeats')
        self._interval_s, self._grace_s, self._callback = interval_s, grace_s, stale_callback

    def record_heartbeat(self, trial_id: int) -> None:
        self._beats.mkdir(exist_ok=True)
        (self._beats / str(trial_id)).touch()

    def _get_stale_trial_ids(self, study_id: int) -> list[int]:
        now, stale = time.time(), []
        for trial in self.get_all_trials(study_id, deepcopy=False, states=(TrialState.RUNNING,)):
            try:
                beat = (self._beats / str(trial._trial_id)).stat().st_mtime  # noqa: SLF001
            except FileNotFoundError:  # never beat (as RDBStorage: not stale)
                continue
            if now - beat > self._grace_s:
                stale.append(trial._trial_id)  # noqa: SLF001
        return stale

    def get_heartbeat_interval(self) -> int:
        return self._interval_s

    def get_heartbeat_stale_trial_callback(
            self) -> Callable[[optuna.Study, FrozenTrial], None] | None:
        return self._callback

    def set_trial_state_values(self, trial_id: int, state: TrialState,
                               values: list[float] | None = None) -> bool:
        if not state.is_finished():
            return super().set_trial_state_values(trial_id, state, values)
        self._beats.mkdir(exist_ok=True)
        with open(self._beats / '.lock', 'a') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            trial = self.get_trial(trial_id)  # read after every other process's write
            if trial.state.is_finished():
                raise UpdateFinishedTrialError(f'trial {trial.number} has already finished')
            changed = super().set_trial_state_values(trial_id, state, values)
        (self._beats / str(trial_id)).unlink(missing_ok=True)
        return changed
