"""What a ROS user types: a colcon build of this package, then ``ros2 run``, ``ros2 launch``,
``ros2 param``, ``ros2 topic`` and ``ros2 service`` (the real ros2cli of ``../shared/ros2cli``)."""

import importlib.util
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml

from lidartune_ros.ros.environment import ros_environment

from conftest import nodes_of_this_session, output_of

ROOT = Path(__file__).resolve().parents[1]
ROS2 = ROOT.parent / 'shared' / 'ros2cli' / 'ros2'
pytestmark = [pytest.mark.skipif(not ROS2.is_file(), reason='no ../shared/ros2cli'),
              pytest.mark.xdist_group('colcon')]  # one worker builds the workspace once


@pytest.fixture(scope='module')
def workspace(tmp_path_factory) -> Path:
    """This package built by colcon into a fresh workspace; returns its install/."""
    colcon = shutil.which('colcon') or str(Path(sys.executable).parent / 'colcon')
    if not Path(colcon).is_file():
        pytest.skip('colcon is not installed (colcon-common-extensions)')
    ws = tmp_path_factory.mktemp('ws')
    subprocess.run([colcon, '--log-base', str(ws / 'log'), 'build', '--paths', str(ROOT),
                    '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install')],
                   check=True, capture_output=True, cwd=ws, timeout=300)
    return ws / 'install'


def _user_shell(install: Path, *command: str, **kwargs) -> subprocess.Popen:
    """``command`` as a user runs it: setup.bash sourced, ``ros2`` and no venv on PATH, our
    loopback."""
    script = f'source {install}/setup.bash && export PATH={ROS2.parent}:/usr/bin:/bin && ' \
        'exec "$@"'
    env = {**ros_environment(), 'ROS2_PYTHON': sys.executable}
    return subprocess.Popen(['bash', '-c', script, 'ros2', str(ROS2), *command], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            **kwargs)


def _ros2(install: Path, *command: str, timeout: float = 120) -> str:
    proc = _user_shell(install, *command)
    out, _ = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, out[-2000:]
    return out


@pytest.mark.slow
def test_ros2_run_the_tuner_with_workers_watch_and_stop_it(workspace, tmp_path, small_bag):
    config, out = tmp_path / 'tuner.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump({
        'study': {'name': 'ros2cli', 'sampler': {'type': 'random', 'seed': 0}},
        'target': {'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                               'pointcloud_topic:=/points', '-p',
                               'registration.max_num_threads:=1']},  # no lidartune on PATH
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'data': {'train': [str(small_bag)]}, 'objective': {'metric': 'rpe'}}))
    tuner = _user_shell(workspace, 'run', 'lidartune_ros', 'tuner', '--ros-args',
                        '-p', f'config:={config}', '-p', f'out:={out}',
                        '-p', 'n_trials:=600', '-p', 'workers:=2')
    try:
        trial = _ros2(workspace, 'topic', 'echo', '--once', '--no-daemon',
                      '/lidartune_tuner/trial', 'std_msgs/msg/String', timeout=180)
        assert '"number": ' in trial and '"state": ' in trial
        # --timeout: discovery without the daemon takes longer than its 1 s on a busy host
        assert 'Integer value is: 600' in _ros2(workspace, 'param', 'get', '--no-daemon',
                                               '--timeout', '10', '/lidartune_tuner', 'n_trials')
        assert 'success=True' in _ros2(workspace, 'service', 'call', '/lidartune_tuner/stop',
                                       'std_srvs/srv/Trigger')
        log = output_of(tuner, 180)
    finally:
        tuner.kill()
    assert tuner.returncode == 0, log[-3000:]
    study = optuna.load_study(study_name='ros2cli', storage=f'sqlite:///{out / "study.db"}')
    assert 1 <= len(study.trials) < 600  # stopped: a study far longer than the calls
    assert (out / 'worker1.log').is_file() and (out / 'best_params.yaml').is_file()


def _config(tmp_path: Path, bag: Path, n_trials: int = 60) -> Path:
    config = tmp_path / 'tuner.yaml'
    config.write_text(yaml.safe_dump({
        'study': {'name': 'launched', 'n_trials': n_trials,
                  'sampler': {'type': 'random', 'seed': 0}},
        'target': {'command': ['lidartune', 'kiss-icp-node', '--ros-args', '-r',
                               'pointcloud_topic:=/points', '-p',
                               'registration.max_num_threads:=1']},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}))
    return config


@pytest.mark.slow
def test_ros2_launch_runs_a_study_and_ctrl_c_stops_it_with_its_outputs(workspace, tmp_path,
                                                                       small_bag):
    out = tmp_path / 'out'
    config = _config(tmp_path, small_bag)
    done = _ros2(workspace, 'launch', 'lidartune_ros', 'tune.launch.py', f'config:={config}',
                 'n_trials:=3', f'out:={out}', timeout=300)
    assert 'process has finished cleanly' in done, done[-3000:]
    study = optuna.load_study(study_name='launched', storage=f'sqlite:///{out / "study.db"}')
    assert [t.state.name for t in study.trials] == ['COMPLETE'] * 3
    assert (out / 'summary.md').is_file()

    again = tmp_path / 'again'
    launch = _user_shell(workspace, 'launch', 'lidartune_ros', 'tune.launch.py',
                         f'config:={config}', f'out:={again}')
    try:
        deadline = time.monotonic() + 180
        while _complete(again) < 1 and time.monotonic() < deadline:
            time.sleep(0.5)
        launch.send_signal(signal.SIGINT)  # Ctrl-C in the terminal of ros2 launch
        log = output_of(launch, 180)
    finally:
        launch.kill()
    assert 'Traceback' not in log, log[-3000:]
    assert (again / 'best_params.yaml').is_file() and (again / 'report.html').is_file()
    assert 'Interrupted' in (again / 'summary.md').read_text()
    assert not nodes_of_this_session(), 'a node outlived ros2 launch'


def _until_answered(install: Path, *command: str, timeout: float = 120) -> str:
    """``ros2 COMMAND``'s output once it succeeds (a launched node may take a while to come
    up on a busy machine)."""
    deadline = time.monotonic() + timeout
    while True:
        proc = _user_shell(install, *command)
        out, _ = proc.communicate(timeout=timeout)
        if proc.returncode == 0 or time.monotonic() > deadline:
            assert proc.returncode == 0, out[-2000:]
            return out


def _complete(out: Path) -> int:
    try:
        study = optuna.load_study(study_name='launched', storage=f'sqlite:///{out / "study.db"}')
    except Exception:  # noqa: BLE001 - not created yet
        return 0
    return len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,)))


def test_ros2_launch_starts_a_bundled_node_as_kiss_icp_s_launch_file_does(workspace,
                                                                          tmp_path):
    params = tmp_path / 'best_params.yaml'
    params.write_text(yaml.safe_dump({'kiss_icp_node': {'ros__parameters': {
        'mapping.voxel_size': 0.7, 'registration.max_num_threads': 1}}}))
    node = _user_shell(workspace, 'launch', 'lidartune_ros', 'kiss_icp.launch.py',
                       'topic:=/velodyne_points', f'config_file:={params}',
                       'invert_odom_tf:=true')
    try:
        voxel = _until_answered(workspace, 'param', 'get', '--no-daemon', '--timeout', '10',
                                '/kiss_icp_node', 'mapping.voxel_size')
        invert = _until_answered(workspace, 'param', 'get', '--no-daemon', '--timeout', '10',
                                 '/kiss_icp_node', 'invert_odom_tf')
        topics = _until_answered(workspace, 'node', 'info', '--no-daemon', '--spin-time', '3',
                                 '/kiss_icp_node')  # discovery is slow on a busy machine
    finally:
        node.send_signal(signal.SIGINT)
        node.communicate(timeout=60)
    assert 'Double value is: 0.7' in voxel, voxel
    assert '/velodyne_points: sensor_msgs/msg/PointCloud2' in topics, topics
    assert 'Boolean value is: True' in invert, invert
    if importlib.util.find_spec('tf2_msgs'):
        assert '/tf: tf2_msgs/msg/TFMessage' in topics, topics
    assert (workspace / 'lidartune_ros' / 'share' / 'lidartune_ros' / 'rviz' /
            'lidartune.rviz').is_file()  # rviz2 -d $(ros2 pkg prefix --share ...)/rviz/...


USERS_LAUNCH_FILE = """
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():  # the shape of kiss-icp's odometry.launch.py
    return LaunchDescription([
        DeclareLaunchArgument('topic'),
        DeclareLaunchArgument('config_file', default_value=DEFAULTS),  # its config/*.yaml
        Node(package='lidartune_ros', executable='kiss_icp_node', name='kiss_icp_node',
             remappings=[('pointcloud_topic', LaunchConfiguration('topic'))],
             parameters=[{'registration.max_num_threads': 1},
                         LaunchConfiguration('config_file')]),
    ])
"""


@pytest.mark.slow
def test_a_node_started_by_the_users_launch_file_is_respawned_with_each_trials_values(
        workspace, tmp_path, small_bag):
    """target.launch: every run is ``ros2 launch FILE topic:=/points config_file:=PARAMS``;
    each trial's values are the node's (respawn reads them back, else the trial FAILs)."""
    defaults = tmp_path / 'config.yaml'
    defaults.write_text(yaml.safe_dump({'kiss_icp_node': {'ros__parameters': {
        'data.max_range': 100.0}}}))
    (tmp_path / 'odometry.launch.py').write_text(f'DEFAULTS = {str(defaults)!r}\n' +
                                                 USERS_LAUNCH_FILE)
    config, out = tmp_path / 'tuner.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump({
        'study': {'name': 'launch_target', 'n_trials': 3,
                  'sampler': {'type': 'random', 'seed': 0}},
        'target': {'node': '/kiss_icp_node', 'mode': 'respawn',
                   'launch': {'file': 'odometry.launch.py',  # beside the config
                              'arguments': {'topic': '/points'}}},
        'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
        'data': {'train': [str(small_bag)]}, 'objective': {'metric': 'rpe'}}))
    tuner = _user_shell(workspace, 'run', 'lidartune_ros', 'tuner', '--ros-args',
                        '-p', f'config:={config}', '-p', f'out:={out}')
    log = output_of(tuner, 300)
    assert tuner.returncode == 0, log[-3000:]
    study = optuna.load_study(study_name='launch_target',
                              storage=f'sqlite:///{out / "study.db"}')
    assert [t.state.name for t in study.trials] == ['COMPLETE'] * 3, log[-3000:]
    voxels = {t.params['mapping.voxel_size'] for t in study.trials}
    assert len(voxels) == 3  # three values, each read back from the launched node
    assert not nodes_of_this_session(), 'a launched node outlived its run'
