"""The tuner as a ROS node: trials on ~/trial, best on ~/best_params, ~/stop, its parameters."""

import json
import subprocess
import sys
from pathlib import Path as FilePath

import numpy as np
import optuna
import pytest
import yaml
from nav_msgs.msg import Path
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from lidartune_ros.ros.environment import ros_environment

from conftest import NODE_COMMAND, wait_for


def _spin_until(node, predicate, timeout: float) -> bool:
    return wait_for(lambda: node.executor.spin_once(timeout_sec=0.05) or predicate(), timeout,
                    0.0)


def _positions(path) -> np.ndarray:
    return np.array([[s.pose.position.x, s.pose.position.y, s.pose.position.z]
                     for s in path.poses])


@pytest.mark.slow  # 11-81 s: a study that starts its own node, stopped after two trials
def test_watch_and_stop_a_running_study(tmp_path, small_bag, small_seq, ros_node):
    cfg = {'study': {'name': 'watched', 'n_trials': 400,
                     'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/kiss_icp_node', 'command': NODE_COMMAND},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
           'fixed': {'data.max_range': 100},
           'data': {'train': [str(small_bag)]}, 'objective': {'metric': 'rpe'}}
    config = tmp_path / 'watched.yaml'
    config.write_text(yaml.safe_dump(cfg))
    out = tmp_path / 'out'
    trials, best = [], []
    ros_node.create_subscription(String, '/lidartune_tuner/trial',
                                 lambda m: trials.append(json.loads(m.data)), 100)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
    ros_node.create_subscription(String, '/lidartune_tuner/best_params',
                                 lambda m: best.append(yaml.safe_load(m.data)), latched)
    paths: dict[str, list] = {'ground_truth': [], 'trial': [], 'best': []}
    for name, got in paths.items():
        ros_node.create_subscription(Path, f'/lidartune_tuner/{name}/path', got.append, latched)
    from rcl_interfaces.msg import Log
    rosout: list[str] = []
    ros_node.create_subscription(Log, '/rosout', lambda m: rosout.append(m.msg)
                                 if m.name == 'lidartune_tuner' else None, 100)
    exe = str(FilePath(sys.executable).parent / 'lidartune')
    proc = subprocess.Popen([exe, 'tune', str(config), '--out', str(out), '--n-trials', '400'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=ros_environment())
    try:
        params = AsyncParameterClient(ros_node, '/lidartune_tuner')
        assert _spin_until(ros_node, lambda: len(trials) >= 2, 180), 'no trial messages'
        future = params.get_parameters(['n_trials', 'study', 'config'])
        assert _spin_until(ros_node, future.done, 10)
        values = [v for v in future.result().values]
        assert values[0].integer_value == 400 and values[1].string_value == ''
        assert values[2].string_value == str(config)
        stop = ros_node.create_client(Trigger, '/lidartune_tuner/stop')
        assert stop.wait_for_service(timeout_sec=10)
        answer = stop.call_async(Trigger.Request())
        assert _spin_until(ros_node, answer.done, 10) and answer.result().success
        log, _ = proc.communicate(timeout=120)
        _spin_until(ros_node, lambda: False, 1.0)  # drain the last messages
    finally:
        proc.kill()
    assert proc.returncode == 0, log[-2000:]
    study = optuna.load_study(study_name='watched', storage=f'sqlite:///{out / "study.db"}')
    assert 2 <= len(study.trials) < 400  # stopped: a study far longer than the calls
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    assert [m['number'] for m in trials] == [t.number for t in study.trials]
    assert best and 'kiss_icp_node' in best[-1]
    assert best[-1]['kiss_icp_node']['ros__parameters']['data.max_range'] == 100.0  # fixed too
    assert any(line.startswith('trial 0 (baseline) COMPLETE') for line in rosout), rosout[:5]
    assert '[INFO]' not in log  # once on the terminal: ours, not rclpy's copy
    assert (out / 'best_params.yaml').is_file() and (out / 'summary.md').is_file()
    # rviz's view: the ground truth, each trial's run and the best one, from the first pose
    truth = (np.linalg.inv(small_seq.gt.poses[0]) @ small_seq.gt.poses)[:, :3, 3]
    assert np.allclose(_positions(paths['ground_truth'][-1]), truth, atol=1e-6)
    assert len(paths['trial']) == len(trials) and paths['best']
    runs = dict(zip([m['number'] for m in trials], paths['trial']))
    assert paths['best'][-1] == runs[trials[-1]['best_number']]
    assert len(paths['best'][-1].poses) == len(small_seq.stamps_ns)
    assert paths['best'][-1].header.frame_id == 'map'


def test_the_storage_parameter_shows_the_url_masked():
    import rclpy

    from lidartune_ros.ros.tuner_node import TunerNode
    url = 'postgresql://tuner:s3cret@db-host/db'
    context = rclpy.Context()
    context.init(args=['--ros-args', '-p', f'storage:={url}'])  # as `ros2 run ... -p` gives it
    try:
        for overrides in ({}, {'storage': url}):  # -p storage:=URL, lidartune tune --storage
            node = TunerNode(overrides, context=context)
            try:
                assert node.get_parameter('storage').value == 'postgresql://tuner:***@db-host/db'
                assert node.storage == url  # what the study opens
                assert node.describe_parameter('storage').read_only
            finally:
                node.destroy_node()
    finally:
        context.try_shutdown()


def test_workers_get_the_storage_url_through_the_environment_only(tmp_path):
    from types import SimpleNamespace

    from lidartune_ros.config import parse_config
    from lidartune_ros.ros.tuner_node import worker_argv
    node = SimpleNamespace(setting=lambda name: {'config': 'c.yaml', 'force_resume': False,
                                                  'network': ''}[name])
    argv = worker_argv(node, parse_config({'data': {'train': ['a']}}), tmp_path, 'study')
    assert '--storage' not in argv and not any('s3cret' in a for a in argv)


def test_the_installed_rviz_config_shows_the_tuners_three_paths():
    from lidartune_ros.ros.tuner_node import PATH_FRAME
    root = FilePath(__file__).resolve().parents[1]
    rviz = yaml.safe_load((root / 'rviz' / 'lidartune.rviz').read_text())
    shown = {d['Topic']['Value']: d['Topic']['Durability Policy']
             for d in rviz['Visualization Manager']['Displays'] if d['Class'].endswith('/Path')}
    assert shown == {f'/lidartune_tuner/{name}/path': 'Transient Local'
                     for name in ('ground_truth', 'trial', 'best')}
    assert rviz['Visualization Manager']['Global Options']['Fixed Frame'] == PATH_FRAME
    assert "'rviz/lidartune.rviz'" in (root / 'setup.py').read_text()  # in share/
