"""Parallel workers on one study: local SQLite and a real PostgreSQL server (127.0.0.1:5432)."""

import signal
import subprocess
import sys
import uuid
from pathlib import Path

import optuna
import pytest
import yaml

from lidartune_ros.rosenv import ros_environment
from lidartune_ros.storage import mask_url

from conftest import NODE_COMMAND, wait_for

POSTGRES = 'postgresql+psycopg2://postgres@127.0.0.1:5432/test'
COMPLETE, FAIL = optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL


def _postgres_or_skip() -> str:
    import sqlalchemy
    try:
        with sqlalchemy.create_engine(POSTGRES).connect():
            return POSTGRES
    except Exception as err:  # noqa: BLE001
        pytest.skip(f'no PostgreSQL on 127.0.0.1:5432 ({type(err).__name__}); .ci/run starts it')


@pytest.fixture(params=['sqlite', 'postgresql'])
def storage(request, tmp_path):
    if request.param == 'postgresql':
        return _postgres_or_skip()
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
    return optuna.load_study(study_name=name, storage=storage)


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


def test_worker_killed_mid_trial_is_failed_stale_and_retried(tmp_path, small_bag):
    storage = _postgres_or_skip()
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
            busy = {t.user_attrs.get('worker', '').rsplit(':', 1)[-1] for t in running}
            return next((int(pid) for pid in found if pid in busy), None)
        assert wait_for(lambda: worker_in_a_trial() is not None, 120, 0.1)
        victim = worker_in_a_trial()
        subprocess.run(['kill', f'-{signal.SIGKILL.value}', str(victim)])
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
