"""Faults during a study: the node dies, the tuner is interrupted; nothing finished is lost."""

import contextlib
import datetime
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml

from lidartune_ros.ros.environment import ros_environment

from conftest import (
    NODE_COMMAND,
    alive,
    descendants,
    output_of,
    sigkill_leaves_nothing,
    sparse,
    wait_for,
)

SPACE = {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}}


def _config(tmp_path: Path, bag: Path, n_trials: int, **target) -> Path:
    cfg = {'study': {'name': 'faults', 'n_trials': n_trials,
                     'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/kiss_icp_node', 'mode': 'live', 'command': NODE_COMMAND,
                      **target},
           'parameters': SPACE, 'data': {'train': [str(bag)]},
           'objective': {'metric': 'rpe'}, 'replay': {'scan_timeout_s': 3.0}}
    path = tmp_path / 'faults.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what bash does for a background job


def _start_tuner(config: Path, out: Path, sigint_ignored: bool = False) -> subprocess.Popen:
    exe = str(Path(sys.executable).parent / 'lidartune')
    return subprocess.Popen([exe, 'tune', str(config), '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=ros_environment(),
                            preexec_fn=_ignore_sigint if sigint_ignored else None)


def _study(out: Path) -> optuna.Study | None:
    try:
        return optuna.load_study(study_name='faults', storage=f'sqlite:///{out / "study.db"}')
    except Exception:  # noqa: BLE001 - not created yet
        return None


def _n(out: Path, state: optuna.trial.TrialState) -> int:
    study = _study(out)
    return 0 if study is None else len(study.get_trials(states=(state,)))


@contextlib.contextmanager
def _held(pids: list[int]) -> Iterator[None]:
    """The processes ``pids`` stopped (SIGSTOP) inside the block, resumed after: a node held
    keeps its trial RUNNING (a signal or a kill between two trials would find none)."""
    _stop(pids)
    try:
        yield
    finally:
        _resume(pids)


def _stop(pids: list[int]) -> None:
    for pid in pids:
        os.kill(pid, signal.SIGSTOP)


def _resume(pids: list[int]) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGCONT)


def _wait_mid_trial(out: Path, completed: int) -> None:
    """Until ``completed`` trials are done and the next one runs."""
    assert wait_for(lambda: _n(out, optuna.trial.TrialState.COMPLETE) >= completed, 120)
    assert wait_for(lambda: _n(out, optuna.trial.TrialState.RUNNING) == 1, 30)


@pytest.mark.slow
@pytest.mark.parametrize(('sigint_ignored', 'sig'), [(False, signal.SIGINT),
                                                     (True, signal.SIGINT),
                                                     (False, signal.SIGTERM)],
                         ids=['foreground', 'background', 'sigterm'])
def test_sigint_stops_cleanly_and_keeps_finished_trials(tmp_path, small_bag, sigint_ignored,
                                                        sig):
    out = tmp_path / 'out'
    tuner = _start_tuner(_config(tmp_path, small_bag, 50), out, sigint_ignored)
    try:
        _wait_mid_trial(out, 2)
        with _held(descendants(tuner.pid)):
            assert wait_for(lambda: _n(out, optuna.trial.TrialState.RUNNING) == 1, 30)
            tuner.send_signal(sig)
            assert wait_for(lambda: _n(out, optuna.trial.TrialState.FAIL) == 1, 60)
        # it writes the outputs (the HTML report too) before it exits: > 60 s seen in CI
        # with both cores busy
        log = output_of(tuner, 180)
    finally:
        tuner.kill()
    assert tuner.returncode == 130, log[-2000:]
    study = _study(out)
    states = [t.state for t in study.trials]
    assert optuna.trial.TrialState.RUNNING not in states
    failed = [t for t in study.trials if t.state == optuna.trial.TrialState.FAIL]
    assert [t.user_attrs.get('fail_reason') for t in failed] == ['interrupted']
    assert (out / 'trials.csv').read_text().count('\n') == len(study.trials) + 1
    assert 'Traceback' not in log
    # the outputs for the trials so far, as ~/stop writes them, without the final replays
    assert (out / 'best_params.yaml').is_file() and (out / 'report.html').is_file()
    assert 'Interrupted: the train values are those the trials scored' in \
        (out / 'summary.md').read_text()


@pytest.fixture(scope='module')
def long_bag(tmp_path_factory) -> Path:
    """90 sweeps, every 4th point: a replay of seconds, so a kill 0.3 s into a warm trial
    lands in it."""
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.simulate import simulate
    return write_sequence(tmp_path_factory.mktemp('long') / 'long',
                          sparse(simulate('vlp16', 'urban', 90, seed=7, name='long'), 4))


def _trial_with_a_node(out: Path, tuner: subprocess.Popen,
                       skip: list[int]) -> tuple[int, list[int]] | None:
    """The running trial (not the baseline, not in ``skip``) and its live processes."""
    study = _study(out)
    running = [] if study is None else study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    pids = alive(descendants(tuner.pid))  # the node and its guard
    if running and running[0].number not in skip and running[0].number > 0 and pids:
        return running[0].number, pids
    return None


@pytest.mark.slow
def test_node_killed_mid_trial_ten_times_fails_those_trials_and_the_study_goes_on(
        tmp_path, long_bag):
    out, kills = tmp_path / 'out', 10
    config = _config(tmp_path, long_bag, kills + 2)
    data = yaml.safe_load(config.read_text())
    data['study']['max_consecutive_fails'] = 0  # else the 5th kill in a row stops the study
    config.write_text(yaml.safe_dump(data))
    tuner = _start_tuner(config, out)
    killed: list[int] = []
    try:
        for _ in range(kills):
            deadline = time.monotonic() + 120
            while (hit := _trial_with_a_node(out, tuner, killed)) is None:
                assert time.monotonic() < deadline, 'no trial with a node to kill'
                time.sleep(0.05)
            number, pids = hit
            killed.append(number)
            time.sleep(0.3)  # into the trial: set-up or replay
            for pid in pids:  # those only: a later trial's node is not this trial's
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
        log = output_of(tuner, 300)
    finally:
        tuner.kill()
    assert tuner.returncode == 0, log[-2000:]
    study = _study(out)
    failed = study.get_trials(states=(optuna.trial.TrialState.FAIL,))
    assert sorted(t.number for t in failed) == killed, \
        [(t.number, t.user_attrs.get('fail_reason')) for t in failed]
    assert all('died' in t.user_attrs['fail_reason'] for t in failed), \
        [t.user_attrs['fail_reason'] for t in failed]
    assert len(study.trials) == kills + 2
    assert len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))) == 2


@pytest.mark.slow
def test_node_that_rejects_a_value_fails_the_trial_with_its_reason(tmp_path, small_bag):
    config = _config(tmp_path, small_bag, 2)
    data = yaml.safe_load(config.read_text())
    data['fixed'] = {'data.max_range': 5.0, 'data.min_range': 10.0}  # node refuses this pair
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / 'out'
    tuner = _start_tuner(config, out)
    log = output_of(tuner, 300)
    study = _study(out)
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.FAIL]  # the baseline
    assert 'min_range must be below' in study.trials[0].user_attrs['fail_reason']
    assert tuner.returncode == 2, log[-2000:]  # a failing baseline stops the study
    assert log.strip().splitlines()[-1].startswith('lidartune: error: the baseline (trial 0')
    assert (out / 'trials.csv').read_text().count('FAIL') == 1


def test_node_command_never_goes_through_a_shell(tmp_path):
    from lidartune_ros.ros.target import NodeProcess
    marker = tmp_path / 'pwned'
    proc = NodeProcess(['echo', f'value; touch {marker}', f'$(touch {marker})'],
                       ros_environment(), tmp_path / 'echo.log')
    proc.proc.wait(10)
    proc.stop()
    assert not marker.exists()
    assert f'value; touch {marker}' in (tmp_path / 'echo.log').read_text()


@pytest.mark.slow
def test_hung_node_fails_the_trial_within_the_scan_timeout(tmp_path, long_bag):
    out = tmp_path / 'out'
    config = _config(tmp_path, long_bag, 2)  # a replay of seconds: the stop lands in it
    data = yaml.safe_load(config.read_text())
    data['replay'] = {'scan_timeout_s': 1.0}
    config.write_text(yaml.safe_dump(data))
    tuner = _start_tuner(config, out)
    nodes = []
    try:
        _wait_mid_trial(out, 1)
        nodes = descendants(tuner.pid)
        _stop(nodes)  # alive, but silent
        stopped = datetime.datetime.now()
        log = output_of(tuner, 120)
    finally:
        _resume(nodes)  # those the tuner has not killed
        tuner.kill()
    study = _study(out)
    hung = study.trials[1]
    assert hung.state == optuna.trial.TrialState.FAIL
    reason = hung.user_attrs['fail_reason']
    assert 'stopped publishing odometry' in reason or 'did not answer' in reason
    # from the stop: three silent scans of 1 s, plus the parameter call grace (10 s) at most
    assert (hung.datetime_complete - stopped).total_seconds() < 3 * 1.0 + 10.0 + 5.0
    assert tuner.returncode == 0, log[-2000:]


@pytest.mark.slow
def test_tuner_killed_and_started_again_retries_the_stale_trial(tmp_path, small_bag):
    n_trials = 6
    out, config = tmp_path / 'out', _config(tmp_path, small_bag, n_trials)
    tuner = _start_tuner(config, out)
    nodes: list[int] = []

    def held_in_a_trial() -> bool:
        """The node stopped while a trial runs; stopped between two, it is let go on (a
        check, then a stop, missed the last trials of a study under load)."""
        nodes[:] = descendants(tuner.pid)
        _stop(nodes)
        if _n(out, optuna.trial.TrialState.RUNNING) == 1:
            return True
        _resume(nodes)
        return False
    try:
        assert wait_for(lambda: _n(out, optuna.trial.TrialState.COMPLETE) >= 1, 120)
        assert wait_for(held_in_a_trial, 30, 0.05)
        tuner.kill()  # SIGKILL: no handler runs, the trial stays RUNNING
        tuner.wait(30)
    finally:
        _resume(nodes)
        tuner.kill()
    assert wait_for(lambda: not alive(nodes), 10), 'the node outlived its killed tuner'
    before = _study(out)
    done = {t.number: (t.params, t.value) for t in before.trials
            if t.state == optuna.trial.TrialState.COMPLETE}
    stale = before.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    assert len(done) >= 1 and len(stale) == 1
    tuner = _start_tuner(config, out)  # the same command again
    try:
        log = output_of(tuner, 300)
    finally:
        tuner.kill()
    assert tuner.returncode == 0, log[-2000:]
    study = _study(out)
    by_number = {t.number: t for t in study.trials}
    assert all((by_number[n].params, by_number[n].value) == kept for n, kept in done.items())
    assert by_number[stale[0].number].state == optuna.trial.TrialState.FAIL
    retry = [t for t in study.trials
             if t.system_attrs.get('failed_trial') == stale[0].number]
    assert len(retry) == 1 and retry[0].state == optuna.trial.TrialState.COMPLETE
    assert retry[0].params == stale[0].params
    assert len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))) == n_trials


@pytest.mark.slow
def test_diverging_odometry_fails_the_trial_with_the_reason(tmp_path, small_bag):
    config = _config(tmp_path, small_bag, 2)
    data = yaml.safe_load(config.read_text())
    data['replay'] = {'max_step_m': 0.05}  # the car moves ~0.8 m a scan: every step "jumps"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / 'out'
    tuner = _start_tuner(config, out)
    log = output_of(tuner, 300)
    study = _study(out)
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.FAIL], log[-2000:]
    assert study.trials[0].user_attrs['fail_reason'].startswith('diverged: jump of')
    assert tuner.returncode == 2 and 'diverged: jump of' in log.strip().splitlines()[-1]


def test_non_finite_pose_is_divergence():
    from lidartune_ros.data.trajectory import Trajectory
    from lidartune_ros.errors import ReplayError
    from lidartune_ros.tuning.evaluator import check_diverged
    poses = np.tile(np.eye(4), (5, 1, 1))
    poses[:, 0, 3] = np.arange(5) * 0.5
    check_diverged(Trajectory(np.arange(5) * 100_000_000, poses), max_step_m=1.0)
    poses[3, 1, 3] = np.nan
    with pytest.raises(ReplayError, match='non-finite pose'):
        check_diverged(Trajectory(np.arange(5) * 100_000_000, poses), max_step_m=1.0)


DYING_NODE = """
import os, sys
import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from nav_msgs.msg import Odometry
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
rclpy.init(args=sys.argv)
node = rclpy.create_node('kiss_icp_node')
node.declare_parameter('mapping.voxel_size', 1.0, ParameterDescriptor(
    floating_point_range=[FloatingPointRange(from_value=0.1, to_value=5.0)]))
node.create_service(Trigger, '~/reset', lambda req, res: setattr(res, 'success', True) or res)
node.create_publisher(Odometry, 'kiss/odometry', 10)
def die(_msg):
    print('SOPHUS_ENSURE failed: SO3::exp failed! omega: -nan', flush=True)
    os.abort()
node.create_subscription(PointCloud2, 'pointcloud_topic', die, 10)
rclpy.spin(node)
"""


@pytest.mark.slow
def test_a_baseline_whose_node_dies_stops_the_study_naming_the_node_log(tmp_path, small_bag):
    script = tmp_path / 'dying_node.py'
    script.write_text(DYING_NODE)
    config = _config(tmp_path, small_bag, 4, command=[
        sys.executable, str(script), '--ros-args', '-r', 'pointcloud_topic:=/points'])
    out = tmp_path / 'out'
    tuner = _start_tuner(config, out)
    log = output_of(tuner, 300)
    last = log.strip().splitlines()[-1]
    assert tuner.returncode == 2, log[-2000:]
    assert last.startswith('lidartune: error: the baseline (trial 0') and 'node died' in last
    assert f'(see {out / "node.log"}: SOPHUS_ENSURE failed: SO3::exp failed!' in last
    assert len(_study(out).trials) == 1  # not every trial run into the same failure


LAUNCHER = """
import subprocess, sys
sys.exit(subprocess.call(sys.argv[1:]))  # a launcher, as `ros2 run` is: the node a grandchild
"""


@pytest.mark.slow
def test_a_node_behind_a_launcher_dies_with_its_killed_tuner(tmp_path, small_bag):
    launcher = tmp_path / 'launcher.py'
    launcher.write_text(LAUNCHER)
    config = _config(tmp_path, small_bag, 50, command=[sys.executable, str(launcher),
                                                      *NODE_COMMAND])
    out = tmp_path / 'out'
    tuner = _start_tuner(config, out)
    try:
        _wait_mid_trial(out, 1)
        sigkill_leaves_nothing(tuner, 3)  # guard, launcher, node
    finally:
        tuner.kill()
