"""Bad input to ``lidartune tune``: one line naming what and where, exit 2, the study untouched."""

import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml

from lidartune_ros.data.bag_writer import write_sequence

from conftest import NODE_COMMAND, cli, first_fast

STUDY = 'bad_input'


def _config(tmp_path: Path, bag: Path, **sections) -> Path:
    cfg = {'study': {'name': STUDY, 'n_trials': 2}, 'target': {'command': NODE_COMMAND},
           'parameters': {'mapping.voxel_size': {'type': 'float', 'low': 0.5, 'high': 2.0}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    for key, value in sections.items():
        cfg[key] = {**cfg.get(key, {}), **value}
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


def _existing_study(out: Path) -> str:
    """A study with one finished trial, as a previous run leaves it."""
    out.mkdir(parents=True)
    url = f'sqlite:///{out / "study.db"}'
    study = optuna.create_study(study_name=STUDY, storage=url)
    study.add_trial(optuna.trial.create_trial(
        params={'mapping.voxel_size': 1.0}, value=0.25,
        distributions={'mapping.voxel_size': optuna.distributions.FloatDistribution(0.5, 2.0)}))
    return url


def _fails_cleanly(result, *needles: str) -> None:
    assert result.returncode == 2, result.stderr[-2000:]
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert 'Traceback' not in result.stderr
    for needle in needles:
        assert needle in lines[-1], lines[-1]
    assert lines[-1].startswith('lidartune: error:'), lines[-1]


def _untouched(url: str) -> None:
    trials = optuna.load_study(study_name=STUDY, storage=url).trials
    assert [(t.state, t.value) for t in trials] == [(optuna.trial.TrialState.COMPLETE, 0.25)]


@pytest.mark.parametrize('case', ['command_not_found',
                                  pytest.param('never_comes_up', marks=pytest.mark.slow),
                                  pytest.param('exits_at_start', marks=pytest.mark.slow)])
def test_node_problems_leave_the_study_untouched(tmp_path, small_bag, case):
    target = {'command_not_found': {'command': ['no-such-odometry-node', '--ros-args']},
              'never_comes_up': {'command': ['sleep', '60'], 'startup_timeout_s': 2.0},
              'exits_at_start': {'command': ['false']}}[case]
    out = tmp_path / 'out'
    url = _existing_study(out)
    result = cli('tune', str(_config(tmp_path, small_bag, target=target)), '--out', str(out))
    needles = {'command_not_found': ['target.command', 'no-such-odometry-node'],
               'never_comes_up': ['/kiss_icp_node', 'target.startup_timeout_s'],
               'exits_at_start': ['/kiss_icp_node', 'node.log']}[case]
    _fails_cleanly(result, *needles)
    _untouched(url)


@pytest.mark.parametrize('url', first_fast('postgresql+psycopg2://tuner:s3cret@127.0.0.1:9/nope',
                                            'bogus://tuner:s3cret@host/db',
                                            'postgresql://tuner@127.0.0.1:9/nope?password=s3cret',
                                            'postgresql://:s3cret@127.0.0.1:9/nope',
                                            'postgresql:/tuner:s3cret@127.0.0.1:9/nope', keep=3))
def test_wrong_storage_url_is_named_with_the_password_masked(tmp_path, small_bag, url):
    out = tmp_path / 'out'
    result = cli('tune', str(_config(tmp_path, small_bag)), '--out', str(out),
                 '--storage', url, timeout=120)
    _fails_cleanly(result, 'study.storage', '***')
    assert 's3cret' not in result.stderr + result.stdout
    assert 'ROS_DOMAIN_ID' not in result.stderr + result.stdout  # before any node started
    assert not (out / 'trials.csv').exists()


def test_unwritable_output_directory(tmp_path, small_bag):
    blocker = tmp_path / 'file'
    blocker.write_text('not a directory')
    result = cli('tune', str(_config(tmp_path, small_bag)), '--out', str(blocker / 'out'))
    _fails_cleanly(result, str(blocker / 'out'))
    assert blocker.read_text() == 'not a directory'


@pytest.mark.parametrize('bad', first_fast('inf', 'empty', 'all_nan'))
def test_scan_without_valid_points_names_its_index(tmp_path, small_seq, bad):
    clouds = list(small_seq.clouds)
    broken = clouds[7].copy()
    if bad == 'empty':
        broken = broken[:0]
    else:
        broken['x'] = np.nan if bad == 'all_nan' else np.inf
    clouds[7] = broken
    bag = write_sequence(tmp_path / 'broken', replace(small_seq, clouds=tuple(clouds)))
    out = tmp_path / 'out'
    url = _existing_study(out)
    result = cli('tune', str(_config(tmp_path, bag, data={'ground_truth': {
        'topic': '/ground_truth'}})), '--out', str(out))
    _fails_cleanly(result, str(bag), 'scan 7')
    _untouched(url)


def test_some_nan_points_are_dropped_not_an_error(tmp_path, small_seq):
    clouds = list(small_seq.clouds)
    clouds[3] = clouds[3].copy()
    clouds[3]['z'][::2] = np.nan
    bag = write_sequence(tmp_path / 'holes', replace(small_seq, clouds=tuple(clouds)))
    out = tmp_path / 'aug'
    result = cli('augment', str(bag), str(out), '--copies', '1')
    assert result.returncode == 0, result.stderr
    assert (out / 'holes_aug0').is_dir()


@pytest.mark.parametrize('mode', ['live', 'respawn'])
@pytest.mark.slow
def test_a_node_of_another_tuner_is_not_shared(tmp_path, small_bag, ros_node, mode):
    """With target.command the node is the tuner's own; one already on the domain it joins
    (target.network: inherit) is refused."""
    from rclpy.parameter_client import AsyncParameterClient

    from lidartune_ros.ros.environment import ros_environment
    from lidartune_ros.ros.target import NodeProcess
    other = NodeProcess(NODE_COMMAND, ros_environment(), tmp_path / 'other.log')
    try:
        assert AsyncParameterClient(ros_node, '/kiss_icp_node').wait_for_services(30.0)
        out = tmp_path / 'out'
        url = _existing_study(out)
        config = _config(tmp_path, small_bag, target={'mode': mode, 'network': 'inherit'})
        result = cli('tune', str(config), '--out', str(out))
        _fails_cleanly(result, '/kiss_icp_node already runs on ROS_DOMAIN_ID', 'target.command')
        _untouched(url)
        assert other.alive()
    finally:
        other.stop()


@pytest.mark.slow
def test_a_node_that_does_not_connect_is_told_what_to_remap(tmp_path, small_bag):
    unmapped = ['lidartune', 'kiss-icp-node', '--ros-args', '-p',
                'registration.max_num_threads:=1']  # listens on /pointcloud_topic
    config = _config(tmp_path, small_bag, target={'command': unmapped},
                     replay={'scan_timeout_s': 3.0})
    result = cli('tune', str(config), '--out', str(tmp_path / 'out'))
    _fails_cleanly(result, 'node does not connect to /points',
                   'the node subscribes to /pointcloud_topic: remap it '
                   '(-r pointcloud_topic:=/points) or set target.input_topic: /pointcloud_topic')
    assert 'publishes' not in result.stderr.splitlines()[-1]  # its odometry topic is right


@pytest.mark.parametrize('node, value, needle', [
    ('kiss-icp-node', 'mapping.voxel_size:=abc', "expecting type 'DOUBLE'"),
    ('kiss-icp-node', 'mapping.voxel_size:=-5.0', 'out of range'),
    ('genz-icp-node', 'upstream_names:=3', "expecting type 'BOOL'"),
])
def test_a_bundled_node_given_a_bad_value_says_which_in_one_line(node, value, needle):
    result = cli(node, '--ros-args', '-p', value, timeout=60)
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and value.split(':=')[0] in lines[0], lines
    assert 'Traceback' not in result.stderr


@pytest.mark.slow
def test_drift_on_a_sequence_that_is_not_a_loop(tmp_path, small_bag):
    out = tmp_path / 'out'
    url = _existing_study(out)
    result = cli('tune', str(_config(tmp_path, small_bag, objective={'metric': 'drift'})),
                 '--out', str(out))
    _fails_cleanly(result, 'small: not a loop', 'objective.loop_max_gap_m')
    _untouched(url)


@pytest.mark.parametrize('args,needle', [
    (['--n-trials', '-5'], '--n-trials: must be >= 1, got -5'),
    (['--n-trials', '0'], '--n-trials: must be >= 1, got 0'),
    (['--ros-args', '-p', 'n_trials:=5.0'], 'n_trials: must be a whole number, got 5.0'),
    (['--ros-args', '-p', 'n_trials:=-3'], 'n_trials: must be >= 1'),
])
def test_a_trial_count_that_is_not_a_count(tmp_path, small_bag, args, needle):
    out = tmp_path / 'out'
    url = _existing_study(out)
    _fails_cleanly(cli('tune', str(_config(tmp_path, small_bag)), '--out', str(out), *args),
                   needle)
    _untouched(url)


def test_the_storage_url_from_the_environment(tmp_path, small_bag):
    import os
    out = tmp_path / 'out'
    env = {**os.environ, 'LIDARTUNE_STORAGE': 'bogus://tuner:s3cret@host/db'}
    exe = shutil.which('lidartune') or str(Path(sys.executable).parent / 'lidartune')
    result = subprocess.run([exe, 'tune', str(_config(tmp_path, small_bag)), '--out', str(out)],
                            capture_output=True, text=True, timeout=120, env=env)
    _fails_cleanly(result, 'study.storage', 'bogus://tuner:***@host/db')
    assert 's3cret' not in result.stderr + result.stdout


@pytest.mark.slow
def test_the_storage_url_from_a_file(tmp_path, small_bag):
    secret = tmp_path / 'storage.url'
    secret.write_text('\nbogus://tuner:s3cret@host/db\n')
    config = _config(tmp_path, small_bag, study={'storage_file': str(secret)})
    result = cli('tune', str(config), '--out', str(tmp_path / 'out'))
    _fails_cleanly(result, 'study.storage', 'bogus://tuner:***@host/db')
    assert 's3cret' not in result.stderr + result.stdout
    secret.write_text('')
    _fails_cleanly(cli('tune', str(config), '--out', str(tmp_path / 'out')),
                   'study.storage_file:', 'is empty')


def test_a_bag_that_cannot_be_written_says_so_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    import sqlite3

    from rosbags.rosbag2 import Writer

    from lidartune_ros import cli as lidartune_cli

    def disk_full(self, *args, **kwargs):
        raise sqlite3.OperationalError('database or disk is full')

    monkeypatch.setattr(Writer, 'write', disk_full)
    out = tmp_path / 'sim'
    code = lidartune_cli.main(['simulate', str(out), '--frames', '2', '--sensor', 'vlp16'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith('lidartune: error: ') and 'database or disk is full' in err[-1]
    assert 'could not write the bag' in err[-1] and str(out) in err[-1]
    assert list(tmp_path.iterdir()) == []  # neither the bag nor its staging folder
