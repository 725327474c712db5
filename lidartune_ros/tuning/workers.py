"""Many workers on one study: a lock around "count, then ask", heartbeats, worker processes.

Workers may run on one host (``--workers N``: one process and one node each, in its own ROS
domain) or on many hosts sharing a PostgreSQL study. The gate makes ``n_trials`` an exact
global cap; heartbeats let a killed worker's trial be failed and retried by the others.
"""

import fcntl
import logging
import os
import socket
import subprocess
import sys
import threading
import time
import warnings
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import optuna
from optuna.storages import BaseStorage

from lidartune_ros.guard import die_with_parent
from lidartune_ros.storage_url import HEARTBEAT_S, driver_url, scrub, storage_file
from lidartune_ros.study_attrs import FAIL_REASON
from lidartune_ros.tuning.stop_rules import INTERRUPTED

LOG = logging.getLogger('lidartune')

WAITING, RUNNING = optuna.trial.TrialState.WAITING, optuna.trial.TrialState.RUNNING
FAIL = optuna.trial.TrialState.FAIL
COUNTED = (WAITING, RUNNING, optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
FILE_SCHEMES = ('sqlite:///', 'journal:///')  # storages in one file on one host


class TrialGate:
    """A lock shared by every worker of a study: PostgreSQL advisory lock or a file lock
    (SQLite, journal file)."""

    def __init__(self, url: str, study_name: str) -> None:
        self.url, self.key = url, zlib.crc32(study_name.encode()) & 0x7FFFFFFF
        self._engine = None
        self._path: Path | None = None
        if url.startswith('postgresql'):
            import sqlalchemy
            self._engine = sqlalchemy.create_engine(driver_url(url), pool_pre_ping=True)
        file = storage_file(url)  # a lock file beside the storage's file
        if file is not None:
            self._path = file.with_name(f'{file.name}.gate')  # not .lock: the journal's own

    @contextmanager
    def __call__(self) -> Iterator[None]:
        if self._engine is not None:
            import sqlalchemy
            with self._engine.connect() as conn:
                conn.execute(sqlalchemy.text('SELECT pg_advisory_lock(:k)'), {'k': self.key})
                try:
                    yield
                finally:
                    conn.execute(sqlalchemy.text('SELECT pg_advisory_unlock(:k)'),
                                 {'k': self.key})
        elif self._path is not None:
            with open(self._path, 'a') as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(lock, fcntl.LOCK_UN)
        else:  # other storages: best effort, the cap may be passed by (workers - 1)
            yield


@contextmanager
def heartbeat(storage: BaseStorage, trial: optuna.Trial, url: str) -> Iterator[None]:
    """Record the trial's heartbeat while it runs (what ``Study.optimize`` does for us);
    ``url``: the storage's, kept out of the warnings."""
    interval = getattr(storage, 'get_heartbeat_interval', lambda: None)()
    if not interval:
        yield
        return
    trial_id = trial._trial_id  # noqa: SLF001 - the id heartbeats are recorded under
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(interval):
            try:
                storage.record_heartbeat(trial_id)
            except Exception as err:  # noqa: BLE001 - a database hiccup: beat again next time
                LOG.warning('heartbeat of trial %d not recorded: %s', trial.number,
                            scrub(str(err).splitlines()[0] if str(err) else repr(err), url))

    storage.record_heartbeat(trial_id)
    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def counted_trials(trials: list[optuna.trial.FrozenTrial]) -> int:
    """Trials toward ``n_trials``: all but those a dead worker left (failed stale, retried)
    and those a Ctrl-C or SIGTERM cut short: a resumed study runs them again (with the
    sampler seeded by this count, drawing the same parameters).

    A trial the tuner itself fails carries a ``fail_reason``; a stale one does not.
    """
    return sum(1 for t in trials if t.state in COUNTED
               or (t.state == FAIL and t.user_attrs.get(FAIL_REASON, INTERRUPTED)
                   != INTERRUPTED))


def run_shared(study: optuna.Study, gate: TrialGate, n_trials: int,
               run_trial: Callable[[optuna.Trial], None],
               hold: Callable[[], bool] = lambda: False,
               check: Callable[[list[optuna.trial.FrozenTrial]], None] = lambda trials: None,
               before_ask: Callable[[int], None] = lambda counted: None) -> None:
    """Ask and run trials until the study holds ``n_trials`` (with every other worker).

    ``check`` sees the trials (every worker's) before each ask and raises to stop the study;
    ``before_ask`` gets the number of trials counted toward ``n_trials`` so far.

    Stale trials of dead workers are failed (and re-queued by the storage's callback) on
    the way, checked once per heartbeat interval; ``hold`` blocks while paused and says when
    to stop early. One read of the trials per loop: finished ones come from Optuna's cache.
    """
    checked = -float('inf')
    with warnings.catch_warnings():
        # heartbeats with ask/tell are ours (``heartbeat``), not Study.optimize's
        warnings.filterwarnings('ignore', 'Heartbeat of storage', UserWarning)
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        while not hold():
            if time.monotonic() - checked >= HEARTBEAT_S:
                optuna.storages.fail_stale_trials(study)
                checked = time.monotonic()
            with gate():
                trials = study.get_trials(deepcopy=False)
                check(trials)
                open_trials = [t for t in trials if t.state in (WAITING, RUNNING)]
                full = counted_trials(trials) >= n_trials
                if full and not open_trials:
                    return
                waiting = any(t.state == WAITING for t in open_trials)
                trial = None
                if waiting or not full:
                    before_ask(counted_trials(trials))
                    trial = study.ask()
            if trial is None:  # others still run trials; one may be stale and retried
                time.sleep(1.0)
                checked = -float('inf')
                continue
            run_trial(trial)


def worker_id() -> str:
    """``host:pid`` of this process, stored with each of its trials."""
    return f'{socket.gethostname()}:{os.getpid()}'


def worker_seed(seed: int, shared: bool) -> int:
    """The sampler seed of this process: ``seed`` itself unless other processes share the
    study, which would otherwise draw the very same parameters in TPE's random start-up."""
    return (seed + zlib.crc32(worker_id().encode())) % 2**32 if shared else seed


def spawn_workers(n_workers: int, argv: list[str], out: Path,
                  env: dict[str, str] | None = None) -> list[subprocess.Popen]:
    """Start workers 1..n-1 as ``lidartune tune ... --worker-of-pool``, in process groups of
    their own (a Ctrl-C is the main process's to pass on), dying with it. Each is
    ``/lidartune_tuner_worker<i>`` beside ``/lidartune_tuner`` and keeps its node on a
    private loopback domain of its own."""
    procs = []
    for index in range(1, n_workers):
        log = open(out / f'worker{index}.log', 'ab')
        procs.append(subprocess.Popen([sys.executable, '-m', 'lidartune_ros', 'tune', *argv,
                                       '--worker-of-pool', '--ros-args', '-r',
                                       f'__node:=lidartune_tuner_worker{index}'],
                                      env={**os.environ, **(env or {})},
                                      stdin=subprocess.DEVNULL, stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True,
                                      preexec_fn=die_with_parent))
        log.close()
    return procs
