"""Parallel workers on one study: local SQLite, a journal file and a real PostgreSQL server
(127.0.0.1:5432)."""

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import optuna
import pytest
import yaml

from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.storage_url import make_storage, mask_url

from conftest import NODE_COMMAND, postgres_or_skip, sigkill_leaves_nothing, wait_for

COMPLETE, FAIL = optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL


@pytest.fixture(params=['sqlite', 'journal', 'postgresql'])
def storage(request, tmp_path):
    if request.param == 'postgresql':
        return postgres_or_skip()
    if request.param == 'journal':
        return f'journal:///{tmp_path / "shared.journal"}'
    return f'sqlite:///{tmp_path / "shared.db"}'


def _config(tmp_path: Path, bag: Path, n_trials: int, workers: int) -> Path:
    cfg = {'study': {'name': f'pool_{uuid.uuid4().hex[:8]}', 'n_trials': n_trials,
                     'workers': workers,  # TPE's random start-up: every worker seeded alike
                     'sampler': {'type': 'tpe', 'seed': 0, 'n_startup_trials': 8}},
           'target': {'node': '/kiss_icp_node', 'mode': 'live', 'command': NODE_COMMAND},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0},
                          'mapping.max_points_per_voxel': {'type': 'int', 'low': 5,
                                                           'high': 40}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    path = tmp_path / 'pool.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


def _tune(config: Path, out: Path, storage: str) -> subprocess.Popen:
    exe = str(Path(sys.executable).parent / 'lidartune')
    return subprocess.Popen([exe, 'tune', str(config), '--out', str(out), '--storage', storage],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=ros_environment())


def _load(config: Path, storage: str) -> optuna.Study:
    name = yaml.safe_load(config.read_text())['study']['name']
    return optuna.load_study(study_name=name, storage=make_storage(storage))


@pytest.mark.slow
def test_three_workers_share_one_study_exactly(tmp_path, small_bag, storage):
    # Workers join ~10 s after the main process (their own discovery check and node start-up),
    # when it has run about 12 trials of this small sequence: leave them some.
    n_trials = 24
    config, out = _config(tmp_path, small_bag, n_trials, 3), tmp_path / 'out'
    proc = _tune(config, out, storage)
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, log[-3000:]
    study = _load(config, storage)
    numbers = [t.number for t in study.trials]
    assert sorted(numbers) == list(range(n_trials))
    assert all(t.state == COMPLETE for t in study.trials)
    baselines = [t for t in study.trials if t.user_attrs.get('baseline')]
    assert len(baselines) == 1 and baselines[0].number == 0
    params = [tuple(sorted(t.params.items())) for t in study.trials]
    assert len(set(params)) == len(params), 'a parameter set ran twice'
    worker_logs = sorted(p.name for p in out.glob('worker*.log'))
    assert worker_logs == ['worker1.log', 'worker2.log']
    workers = {t.user_attrs['worker'] for t in study.trials}
    assert len(workers) >= 2, f'one process ran every trial: {workers}'
    assert 'secret' not in log and mask_url(storage) in log


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['postgresql', 'journal'])
def test_worker_killed_mid_trial_is_failed_stale_and_retried(tmp_path, small_bag, kind):
    storage = postgres_or_skip() if kind == 'postgresql' else \
        f'journal:///{tmp_path / "shared.journal"}'
    config, out = _config(tmp_path, small_bag, 14, 2), tmp_path / 'out'
    proc = _tune(config, out, storage)
    try:
        def worker_in_a_trial() -> int | None:
            found = subprocess.run(['pgrep', '-f', '-P', str(proc.pid), 'worker-of-pool'],
                                   capture_output=True, text=True).stdout.split()
            try:
                running = _load(config, storage).get_trials(
                    states=(optuna.trial.TrialState.RUNNING,))
            except KeyError:  # study not created yet
                return None
            busy = {t.user_attrs.get('worker', '').rsplit(':', 1)[-1] for t in running
                    if t.params}  # its values drawn: the retry must draw the same
            return next((int(pid) for pid in found if pid in busy), None)

        def killed_in_a_trial() -> bool:
            """SIGKILL a pool worker frozen while its trial still runs (not one that has
            just told its trial's result)."""
            victim = worker_in_a_trial()
            if victim is None:
                return False
            os.kill(victim, signal.SIGSTOP)
            if worker_in_a_trial() == victim:
                os.kill(victim, signal.SIGKILL)
                return True
            os.kill(victim, signal.SIGCONT)
            return False
        assert wait_for(killed_in_a_trial, 120, 0.1)
        log, _ = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 0, log[-3000:]
    study = _load(config, storage)
    failed = [t for t in study.trials if t.state == FAIL]
    retries = [t for t in study.trials if t.system_attrs.get('failed_trial') is not None]
    assert len(failed) == 1 and len(retries) == 1
    assert retries[0].system_attrs['failed_trial'] == failed[0].number
    assert retries[0].params == failed[0].params and retries[0].state == COMPLETE
    assert len(study.get_trials(states=(COMPLETE,))) == 14


def _workers_busy(config: Path, storage: str, proc: subprocess.Popen) -> bool:
    """A worker (not the main process) has started a trial."""
    try:
        trials = _load(config, storage).trials
    except KeyError:  # study not created yet
        return False
    return any(not t.user_attrs.get('worker', '').endswith(f':{proc.pid}') for t in trials
               if 'worker' in t.user_attrs)


@pytest.mark.slow
def test_sigkill_of_the_main_process_leaves_no_process_behind(tmp_path, small_bag):
    storage = f'sqlite:///{tmp_path / "shared.db"}'
    config, out = _config(tmp_path, small_bag, 40, 2), tmp_path / 'out'
    proc = _tune(config, out, storage)
    try:
        assert wait_for(lambda: _workers_busy(config, storage, proc), 120, 0.2)
        sigkill_leaves_nothing(proc, 5)  # its node, the worker, the worker's node, guards
    finally:
        proc.kill()


@pytest.mark.slow
def test_stop_and_pause_reach_every_worker(tmp_path, small_bag, ros_node):
    from std_srvs.srv import Trigger
    storage = f'sqlite:///{tmp_path / "shared.db"}'
    config, out = _config(tmp_path, small_bag, 200, 2), tmp_path / 'out'
    proc = _tune(config, out, storage)
    clients = {name: ros_node.create_client(Trigger, f'/lidartune_tuner/{name}')
               for name in ('stop', 'pause')}

    def call(name: str) -> None:
        assert clients[name].wait_for_service(timeout_sec=30.0)
        future = clients[name].call_async(Trigger.Request())
        assert wait_for(lambda: ros_node.executor.spin_once(timeout_sec=0.05) or future.done(),
                        30, 0)
    try:
        assert wait_for(lambda: _workers_busy(config, storage, proc), 120, 0.2)
        call('pause')
        assert wait_for(lambda: not _load(config, storage).get_trials(
            states=(optuna.trial.TrialState.RUNNING,)), 60, 0.2), 'a worker kept going'
        paused = len(_load(config, storage).trials)
        assert not wait_for(lambda: len(_load(config, storage).trials) > paused, 8, 0.5)
        call('stop')
        log, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, log[-3000:]
    study = _load(config, storage)
    assert len(study.trials) == paused < 200  # stopped where it was paused
    assert (out / 'best_params.yaml').is_file()


def _url(kind: str, tmp_path: Path) -> str:
    return f'journal:///{tmp_path / "s.journal"}' if kind == 'journal' else \
        f'sqlite:///{tmp_path / "s.db"}'


@pytest.mark.parametrize('kind', ['sqlite', 'journal'])
def test_a_trial_without_heartbeats_for_the_grace_is_failed_and_retried(tmp_path, monkeypatch,
                                                                         kind):
    from lidartune_ros import storage_url
    monkeypatch.setattr(storage_url, 'GRACE_S', 1)
    study = optuna.create_study(storage=make_storage(_url(kind, tmp_path)), study_name='beats')
    space = {'x': optuna.distributions.FloatDistribution(0.0, 1.0)}
    dead, alive, silent = (study.ask(space) for _ in range(3))
    study._storage.record_heartbeat(dead._trial_id)  # noqa: SLF001
    time.sleep(2.1)  # SQLite keeps whole seconds: 2 s later by its clock
    study._storage.record_heartbeat(alive._trial_id)  # noqa: SLF001
    optuna.storages.fail_stale_trials(study)
    state = {t.number: t.state for t in study.trials}
    assert state[dead.number] == FAIL
    assert state[alive.number] == state[silent.number] == optuna.trial.TrialState.RUNNING
    retries = [t for t in study.trials if t.system_attrs.get('failed_trial') == dead.number]
    assert len(retries) == 1 and retries[0].state == optuna.trial.TrialState.WAITING
    assert retries[0].params == dead.params


def test_a_journal_trial_is_ended_once_by_two_workers(tmp_path):
    """As on an RDB storage: the second worker to fail a stale trial is told it has ended
    (Optuna's journal says done to both, and both would retry it)."""
    url = _url('journal', tmp_path)
    first = optuna.create_study(storage=make_storage(url), study_name='beats')
    trial = first.ask({'x': optuna.distributions.FloatDistribution(0.0, 1.0)})
    second = make_storage(url)
    assert first._storage.set_trial_state_values(trial._trial_id, FAIL)  # noqa: SLF001
    with pytest.raises(optuna.exceptions.UpdateFinishedTrialError):
        second.set_trial_state_values(trial._trial_id, FAIL)  # noqa: SLF001


def test_a_journal_trial_that_ends_leaves_no_heartbeat_file(tmp_path):
    study = optuna.create_study(storage=make_storage(_url('journal', tmp_path)))
    trial = study.ask({'x': optuna.distributions.FloatDistribution(0.0, 1.0)})
    study._storage.record_heartbeat(trial._trial_id)  # noqa: SLF001
    beats = tmp_path / 's.journal.heartbeats'
    assert (beats / str(trial._trial_id)).is_file()  # noqa: SLF001
    study.tell(trial, 0.5)
    assert not (beats / str(trial._trial_id)).exists()  # noqa: SLF001


def test_a_heartbeat_survives_a_database_error(monkeypatch, caplog):
    import threading

    from lidartune_ros.tuning import workers
    beats, failed_once = [], threading.Event()

    class Flaky:
        def get_heartbeat_interval(self) -> float:
            return 0.05

        def record_heartbeat(self, trial_id: int) -> None:
            if beats and not failed_once.is_set():
                failed_once.set()
                raise RuntimeError('server closed the connection unexpectedly (password s3cret)')
            beats.append(trial_id)

    trial = type('T', (), {'_trial_id': 7, 'number': 3})()
    with workers.heartbeat(Flaky(), trial, 'postgresql://u:s3cret@h/db'):
        assert wait_for(lambda: len(beats) >= 4, 5, 0.01)  # beating on after the error
    assert failed_once.is_set() and set(beats) == {7}
    assert 'not recorded: server closed' in caplog.text and 's3cret' not in caplog.text
