"""The second black box: GenZ-ICP as a node, tuned with nothing KISS-ICP specific."""

import numpy as np
import optuna
import pytest
import yaml
from genz_icp.genz_icp import GenZICP

from lidartune_ros.config import TargetConfig
from lidartune_ros.data import pointcloud
from lidartune_ros.pipelines.genz_icp import TUNABLES, genz_config
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target

from conftest import cli

COMMAND = ['lidartune', 'genz-icp-node', '--ros-args', '-r', 'pointcloud_topic:=/points']


def _in_process(seq, values: dict) -> np.ndarray:
    odometry = GenZICP(genz_config({n: t.default for n, t in TUNABLES.items()} | values))
    poses = []
    for cloud in seq.clouds:
        odometry.register_frame(pointcloud.xyz(cloud), cloud['t'].astype(np.float64))
        poses.append(odometry.last_pose.copy())
    return np.array(poses)


def test_genz_node_describes_its_space_and_tracks(ros_node, tmp_path, small_seq):
    target = Target(ros_node, TargetConfig(node='/genz_icp_node', command=COMMAND),
                    ros_environment(), tmp_path)
    target.start()
    try:
        info = target.describe()
        planarity = info['mapping.planarity_threshold']
        assert planarity.type == 'double' and planarity.low < planarity.value < planarity.high
        assert info['mapping.desired_num_voxelized_points'].type == 'integer'
        player = LockstepPlayer(ros_node, '/points', '/genz/odometry', scan_timeout_s=10.0)
        target.set({'mapping.voxel_size': 0.6})  # the defaults (0.3) drift on VLP-16 scans
        target.reset()
        base = player.play(small_seq, alive=target.alive)
        assert base.n_missing == 0
        assert np.array_equal(base.trajectory.stamps_ns, small_seq.stamps_ns)
        np.testing.assert_allclose(base.trajectory.poses, _in_process(
            small_seq, {'mapping.voxel_size': 0.6}), atol=1e-5)
        gt = small_seq.gt.relative_to_first()
        end_error = np.linalg.norm(base.trajectory.positions[-1] - gt.positions[-1])
        assert end_error < 0.05 * np.linalg.norm(gt.positions[-1])
        target.set({'mapping.voxel_size': 1.5})
        target.reset()
        coarse = player.play(small_seq, alive=target.alive)
        assert not np.allclose(coarse.trajectory.poses, base.trajectory.poses, atol=1e-6)
    finally:
        target.stop()


@pytest.mark.slow
def test_tuner_tunes_genz_icp(tmp_path, small_bag, ros_node):
    cfg = {'study': {'name': 'genz', 'n_trials': 3, 'sampler': {'type': 'random', 'seed': 0}},
           'target': {'node': '/genz_icp_node', 'command': COMMAND,
                      'odom_topic': '/genz/odometry'},
           'parameters': {'mapping.planarity_threshold': {'type': 'float', 'low': 0.05,
                                                          'high': 0.5, 'log': True},
                          'mapping.voxel_size': {'type': 'float', 'low': 0.2, 'high': 1.0}},
           'fixed': {'mapping.map_cleanup_radius': 100},  # an int for a double parameter
           'data': {'train': [str(small_bag)]}, 'objective': {'metric': 'rpe'}}
    config = tmp_path / 'genz.yaml'
    config.write_text(yaml.safe_dump(cfg))
    out = tmp_path / 'out'
    result = cli('tune', str(config), '--out', str(out))
    assert result.returncode == 0, result.stderr[-2000:]
    study = optuna.load_study(study_name='genz', storage=f'sqlite:///{out / "study.db"}')
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.COMPLETE] * 3
    assert study.trials[0].params == {'mapping.planarity_threshold': 0.2,
                                      'mapping.voxel_size': 0.3}  # the node's own defaults
    values = yaml.safe_load((out / 'best_params.yaml').read_text())['genz_icp_node'][
        'ros__parameters']
    assert values['mapping.map_cleanup_radius'] == 100.0
    assert isinstance(values['mapping.map_cleanup_radius'], float)  # typed as declared
    target = Target(ros_node, TargetConfig(node='/genz_icp_node', command=COMMAND),
                    ros_environment(), tmp_path)
    try:
        target.start(values)  # --params-file best_params' values, as written
        target.describe()
        target.verify(values)
    finally:
        target.stop()
