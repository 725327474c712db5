"""Zero-configuration tuning: the search space comes from the node's own descriptors."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from lidartune_ros.config import TargetConfig
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.target import ParamInfo, Target
from lidartune_ros.tuning.space import infer_space, space_yaml

from conftest import NODE_COMMAND, cli


def test_inference_rules_without_ranges():
    node = {'icp.max_iterations': ParamInfo('icp.max_iterations', 'integer', 30),
            'icp.tolerance': ParamInfo('icp.tolerance', 'double', 1e-4),
            'voxel': ParamInfo('voxel', 'double', 0.5, low=0.1, high=2.0),
            'use_imu': ParamInfo('use_imu', 'bool', True),
            'map_frame': ParamInfo('map_frame', 'string', 'map'),
            'num_threads': ParamInfo('num_threads', 'integer', 4),
            'locked': ParamInfo('locked', 'double', 1.0, read_only=True),
            'offset': ParamInfo('offset', 'double', 0.0)}
    space, how = infer_space(node)
    assert set(space) == {'icp.max_iterations', 'icp.tolerance', 'voxel', 'use_imu'}
    assert (space['icp.max_iterations'].low, space['icp.max_iterations'].high) == (8, 120)
    assert space['icp.tolerance'].log and space['icp.tolerance'].low == 2.5e-5
    assert how['icp.tolerance'].startswith('guessed') and how['voxel'].startswith('declared')
    assert space['voxel'].log and space['use_imu'].type == 'bool'  # narrowed: a log window
    assert not infer_space(node, full_range=True)[0]['voxel'].log  # 0.1..2: linear
    only, _ = infer_space(node, only=['icp.*'], exclude=['*tolerance'])
    assert set(only) == {'icp.max_iterations'}


def test_declared_ranges_are_narrowed_around_the_value_unless_full_range_is_asked():
    node = {'voxel': ParamInfo('voxel', 'double', 1.0, low=0.01, high=10.0),
            'iterations': ParamInfo('iterations', 'integer', 100, low=1, high=10000),
            'gain': ParamInfo('gain', 'double', 0.5, low=0.2, high=1.0)}
    space, how = infer_space(node)
    assert (space['voxel'].low, space['voxel'].high) == (0.25, 4.0)
    assert (space['iterations'].low, space['iterations'].high) == (25, 400)
    assert (space['gain'].low, space['gain'].high) == (0.2, 1.0)  # inside the window already
    assert how['voxel'].startswith('declared range, narrowed') and how['gain'] == 'declared range'
    whole, _ = infer_space(node, full_range=True)
    assert (whole['voxel'].low, whole['voxel'].high) == (0.01, 10.0)


def test_our_nodes_get_their_curated_space():
    names = ['mapping.voxel_size', 'adaptive_threshold.initial_threshold', 'data.deskew',
             'mapping.max_points_per_voxel', 'adaptive_threshold.min_motion_th',
             'registration.max_num_iterations']
    node = {n: ParamInfo(n, 'double', 1.0, low=0.01, high=10.0) for n in names}
    space, how = infer_space(node, node_name='/kiss_icp_node', exclude=['data.*'])
    assert set(space) == set(names) - {'data.deskew', 'registration.max_num_iterations'}
    assert (space['mapping.voxel_size'].low, space['mapping.voxel_size'].high) == (0.25, 3.0)
    assert set(how.values()) == {'curated (config/spaces/kiss_icp_node.yaml)'}
    evalio = {'pipeline': ParamInfo('pipeline', 'string', 'loam', read_only=True),
              **{n: ParamInfo(n, 'double', 1.0) for n in yaml.safe_load(
                  (Path(__file__).parents[1] / 'config/spaces/loam.yaml').read_text())}}
    _, how = infer_space(evalio, node_name='/evalio_node')
    assert set(how.values()) == {'curated (config/spaces/loam.yaml)'}
    foreign, _ = infer_space(node, node_name='/some_other_node')  # a name we do not ship
    assert 'registration.max_num_iterations' in foreign


def test_a_categorical_without_the_node_value_is_refused_before_the_baseline():
    import pytest

    from lidartune_ros.config import ParamSpec
    from lidartune_ros.errors import ConfigError
    from lidartune_ros.tuning.space import check_against_node
    node = {'registration.kind': ParamInfo('registration.kind', 'string', 'icp')}
    space = {'registration.kind': ParamSpec(type='categorical', choices=['gicp', 'ndt'])}
    with pytest.raises(ConfigError, match=r"parameters.registration.kind: the node's current "
                                          r"value 'icp' \(the baseline, trial 0\) is not among"):
        check_against_node(space, {}, node, '/n')
    check_against_node({'registration.kind': ParamSpec(type='categorical',
                                                       choices=['icp', 'ndt'])}, {}, node, '/n')


def test_inferred_from_the_bundled_node(ros_node, tmp_path):
    target = Target(ros_node, TargetConfig(command=NODE_COMMAND), ros_environment(), tmp_path)
    try:
        target.start()
        described = target.describe()
    finally:
        target.stop()
    space, how = infer_space(described, full_range=True)  # as a foreign node's, whole
    assert 'mapping.voxel_size' in space and 'data.deskew' in space
    assert 'registration.max_num_threads' not in space and 'base_frame' not in space
    assert space['registration.convergence_criterion'].log  # a tolerance spanning decades
    assert all(h.startswith(('declared', 'bool')) for h in how.values())
    block = space_yaml(space)['parameters']
    assert block['mapping.voxel_size'] == {'type': 'float', 'low': 0.01, 'high': 10.0,
                                           'log': True}  # spans three decades
    narrowed, _ = infer_space(described)
    assert space_yaml(narrowed)['parameters']['mapping.voxel_size'] == {
        'type': 'float', 'low': 0.25, 'high': 4.0, 'log': True}  # x0.25..x4 around 1.0


@pytest.mark.slow
def test_tune_auto_against_a_running_node(tmp_path, small_bag):
    exe = str(Path(sys.executable).parent / NODE_COMMAND[0])
    node = subprocess.Popen([exe, *NODE_COMMAND[1:]], env=ros_environment(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = tmp_path / 'out'
    try:
        result = cli('tune', '--auto', '--node', '/kiss_icp_node', '--bag', str(small_bag),
                     '--n-trials', '3', '--only', 'mapping.*', '--out', str(out), timeout=300)
    finally:
        node.terminate()
        try:
            node.wait(30)  # a loaded machine: its ROS shutdown can take seconds
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
            pytest.fail('the node did not stop within 30 s of its SIGTERM')
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'mapping.voxel_size' in result.stderr
    assert 'curated (config/spaces/kiss_icp_node.yaml)' in result.stderr  # ours
    space = yaml.safe_load((out / 'space.yaml').read_text())['parameters']
    assert set(space) == {'mapping.voxel_size', 'mapping.max_points_per_voxel'}
    assert (out / 'best_params.yaml').is_file()
