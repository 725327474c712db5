"""End to end: tune the bundled node on tiny simulated bags, live and respawn."""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
import yaml

from lidartune_ros.config import TargetConfig
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.target import Target

from conftest import NODE_COMMAND, cli, nodes_of_this_session, wait_for

SPACE = {'mapping.voxel_size': {'type': 'float', 'low': 0.3, 'high': 2.0},
         'adaptive_threshold.initial_threshold': {'type': 'float', 'low': 0.5, 'high': 4.0,
                                                  'log': True},
         'mapping.max_points_per_voxel': {'type': 'int', 'low': 5, 'high': 40},
         'data.deskew': {'type': 'bool'}}


def _config(tmp_path: Path, train: Path, test: Path, mode: str, n_trials: int) -> Path:
    cfg = {'study': {'name': f'e2e_{mode}', 'n_trials': n_trials,
                     'sampler': {'type': 'tpe', 'seed': 0, 'n_startup_trials': 2}},
           'target': {'node': '/kiss_icp_node', 'mode': mode, 'command': NODE_COMMAND},
           'parameters': SPACE, 'fixed': {'data.max_range': 100},
           'data': {'train': [str(train)], 'test': [str(test)]},
           'augmentation': {'copies': 1 if mode == 'live' else 0, 'seed': 0},
           'objective': {'metric': 'kitti', 'lengths': [5, 10, 15]}}
    path = tmp_path / f'{mode}.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


def _trials(out: Path) -> list[dict]:
    with open(out / 'trials.csv') as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_live_mode_tunes_resumes_and_writes_loadable_best_params(tmp_path, small_bag, test_bag,
                                                                 ros_node):
    config, out = _config(tmp_path, small_bag, test_bag, 'live', 4), tmp_path / 'out'
    result = cli('tune', str(config), '--out', str(out), timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = _trials(out)
    assert [t['state'] for t in trials] == ['COMPLETE'] * 4
    baseline = trials[0]
    assert float(baseline['mapping.voxel_size']) == 1.0  # the node's own defaults
    assert float(baseline['adaptive_threshold.initial_threshold']) == 2.0
    assert baseline['data.deskew'] == 'True'
    best = min(float(t['value']) for t in trials)
    assert best <= float(baseline['value'])
    summary = (out / 'summary.md').read_text()
    assert '| small | train |' in summary and '| small_test | test |' in summary
    assert (out / 'trajectories' / 'small_test_best.tum').is_file()
    assert (out / 'report.html').is_file() and (out / 'report' / 'history.png').is_file()

    # best_params.yaml is a params file the node loads
    params = yaml.safe_load((out / 'best_params.yaml').read_text())
    values = params['kiss_icp_node']['ros__parameters']
    assert values['data.max_range'] == 100.0 and isinstance(values['data.max_range'], float)
    target = Target(ros_node, TargetConfig(command=NODE_COMMAND), ros_environment(), tmp_path)
    try:
        target.start(values)  # as written: types unknown to the Target, the file's own
        target.describe()
        target.verify(values)
    finally:
        target.stop()

    # rerunning the same command with a larger total resumes the study
    study = optuna.load_study(study_name='e2e_live', storage=f'sqlite:///{out / "study.db"}')
    first_values = [t.value for t in study.trials]
    result = cli('tune', str(config), '--out', str(out), '--n-trials', '6', timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    study = optuna.load_study(study_name='e2e_live', storage=f'sqlite:///{out / "study.db"}')
    assert len(study.trials) == 6 and [t.value for t in study.trials[:4]] == first_values


@pytest.mark.slow
def test_respawn_mode_through_the_ros_executable(tmp_path, small_bag, test_bag):
    """``ros2 run lidartune_ros tuner --ros-args -p config:=FILE`` in respawn mode."""
    config, out = _config(tmp_path, small_bag, test_bag, 'respawn', 3), tmp_path / 'out'
    exe = shutil.which('tuner') or str(Path(sys.executable).parent / 'tuner')
    result = subprocess.run([exe, '--ros-args', '-p', f'config:={config}', '-p', f'out:={out}'],
                            capture_output=True, text=True, timeout=600, env=ros_environment())
    assert result.returncode == 0, result.stderr[-3000:]
    trials = _trials(out)
    assert [t['state'] for t in trials] == ['COMPLETE'] * 3
    assert float(trials[0]['mapping.voxel_size']) == 1.0
    assert min(float(t['value']) for t in trials) <= float(trials[0]['value'])
    assert not list(out.glob('params_*.yaml')), 'a respawn left its params file behind'


def test_search_space_problems_are_listed_before_any_trial(tmp_path, small_bag, test_bag):
    config = _config(tmp_path, small_bag, test_bag, 'live', 2)
    data = yaml.safe_load(config.read_text())
    data['parameters']['mapping.voxel_sise'] = {'type': 'float', 'low': 0.1, 'high': 1.0}
    data['parameters']['mapping.voxel_size'] = {'type': 'float', 'low': 0.001, 'high': 2.0}
    data['parameters']['base_frame'] = {'type': 'categorical', 'choices': ['a', 'b']}
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / 'out'
    result = cli('tune', str(config), '--out', str(out), timeout=300)
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()[-1]
    for needle in ('mapping.voxel_sise: /kiss_icp_node has no such parameter',
                   'outside the node range', 'base_frame: read-only'):
        assert needle in message
    assert not (out / 'trials.csv').exists()
    if (out / 'study.db').exists():
        assert not optuna.get_all_study_summaries(f'sqlite:///{out / "study.db"}')


@pytest.fixture(autouse=True)
def _no_stray_nodes():
    yield
    assert wait_for(lambda: not nodes_of_this_session(), 10), 'a node outlived its tuner'


@pytest.fixture(scope='module')
def kitti_layout(tmp_path_factory) -> Path:
    """HDL-64E scans in the KITTI odometry layout: x, y, z, intensity, no per-point time."""
    from lidartune_ros.data.kitti import write_kitti_layout
    from lidartune_ros.simulate import simulate
    from lidartune_ros.simulate.motion import KITTI_TR
    seq = simulate('hdl64', 'urban', 12, seed=8, name='00')
    return write_kitti_layout(seq, tmp_path_factory.mktemp('kitti') / 'sequences' / '00',
                              KITTI_TR)


@pytest.mark.slow
@pytest.mark.parametrize('timestamps', ['none', 'azimuth'])
def test_a_kitti_sequence_imports_and_tunes_with_deskew_in_the_space(tmp_path, kitti_layout,
                                                                     timestamps):
    bag, out = tmp_path / 'bag', tmp_path / 'out'
    result = cli('import-kitti', str(kitti_layout), str(bag), '--timestamps', timestamps)
    assert result.returncode == 0, result.stderr
    cfg = {'study': {'name': f'kitti_{timestamps}', 'n_trials': 3,
                     'sampler': {'type': 'random', 'seed': 1}},
           'target': {'command': NODE_COMMAND},
           'parameters': {'mapping.voxel_size': SPACE['mapping.voxel_size'],
                          'data.deskew': {'type': 'bool'}},
           'data': {'train': [str(bag)]}, 'objective': {'metric': 'rpe'}}
    (tmp_path / 'kitti.yaml').write_text(yaml.safe_dump(cfg))
    result = cli('tune', str(tmp_path / 'kitti.yaml'), '--out', str(out), timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = _trials(out)
    assert [t['state'] for t in trials] == ['COMPLETE'] * 3  # the baseline: deskew on
    assert trials[0]['data.deskew'] == 'True'
    warned = 'registering without deskew' in (out / 'node.log').read_text()
    assert warned == (timestamps == 'none')


@pytest.mark.slow
def test_a_lidar_inertial_node_is_tuned_on_lidar_and_imu(tmp_path, imu_seq):
    """RKO-LIO on a simulated walk with a 200 Hz IMU, carried in lockstep (and played
    backwards in the reversed copy)."""
    from lidartune_ros.data.bag_writer import write_sequence
    from lidartune_ros.simulate import simulate
    train = write_sequence(tmp_path / 'walk', imu_seq)
    test = write_sequence(tmp_path / 'walk_test', simulate(
        'vlp16', 'urban', 30, seed=8, motion='handheld', imu_rate=200))
    cfg = {'study': {'name': 'lio', 'n_trials': 3,
                     'sampler': {'type': 'tpe', 'seed': 0, 'n_startup_trials': 2}},
           'target': {'node': '/rko_lio_node', 'odom_topic': '/rko_lio/odometry',
                      'command': ['lidartune', 'rko-lio-node', '--ros-args',
                                  '-r', 'pointcloud_topic:=/points', '-r', 'imu_topic:=/imu',
                                  '-p', 'max_num_threads:=1']},
           'parameters': {'voxel_size': {'type': 'float', 'low': 0.3, 'high': 2.0},
                          'max_expected_jerk': {'type': 'float', 'low': 0.5, 'high': 20.0,
                                                'log': True}},
           'data': {'train': [str(train)], 'test': [str(test)]},
           'augmentation': {'copies': 2, 'seed': 0},
           'objective': {'metric': 'rpe'}}
    config, out = tmp_path / 'lio.yaml', tmp_path / 'out'
    config.write_text(yaml.safe_dump(cfg))
    result = cli('tune', str(config), '--out', str(out), timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = _trials(out)
    assert [t['state'] for t in trials] == ['COMPLETE'] * 3
    assert float(trials[0]['voxel_size']) == 1.0  # RKO-LIO's default first
    assert 'IMU message came after' not in (out / 'node.log').read_text()


def _without_reset(config: Path, mode: str) -> Path:
    """The config's node taken for one without a reset service (its service name moved)."""
    data = yaml.safe_load(config.read_text())
    data['target'] = {**data['target'], 'mode': mode, 'reset_service': '/no_such/reset'}
    config.write_text(yaml.safe_dump(data))
    return config


@pytest.mark.slow
def test_auto_mode_respawns_a_node_without_reset(tmp_path, small_bag, test_bag):
    config = _without_reset(_config(tmp_path, small_bag, test_bag, 'respawn', 2), 'auto')
    out = tmp_path / 'out'
    result = cli('tune', str(config), '--out', str(out), timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'target.mode auto: respawn' in result.stderr
    assert [t['state'] for t in _trials(out)] == ['COMPLETE'] * 2


@pytest.mark.slow
def test_live_mode_against_a_node_without_reset_stops_at_start_naming_respawn(tmp_path,
                                                                             small_bag,
                                                                             test_bag):
    config = _without_reset(_config(tmp_path, small_bag, test_bag, 'respawn', 2), 'live')
    out = tmp_path / 'out'
    result = cli('tune', str(config), '--out', str(out), timeout=300)
    assert result.returncode == 2, result.stderr[-3000:]
    last = result.stderr.strip().splitlines()[-1]
    assert 'offers no reset service' in last and 'target.mode: respawn' in last
    assert not (out / 'trials.csv').exists()
