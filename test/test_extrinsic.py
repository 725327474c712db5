"""A rotated, offset IMU: its mount from /tf_static (in-process) or ``imu_to_lidar`` (the
nodes), and LIO as good as with the IMU at the LiDAR, against clearly worse without it."""

from dataclasses import replace

import numpy as np
import pytest

from lidartune_ros.config import ObjectiveConfig, TargetConfig, TunerConfig
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.conversions import mount_pose, mount_value
from lidartune_ros.data.extrinsic import imu_to_lidar
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import replay_in_process
from lidartune_ros.ros.environment import ros_environment
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target
from lidartune_ros.simulate import simulate
from lidartune_ros.tuning.evaluator import Evaluator

from conftest import cli, sparse

MOUNT = [0.1, -0.05, 0.08, 30.0, -20.0, 90.0]  # x y z [m], roll pitch yaw [deg]


RKO_NODE = ['lidartune', 'rko-lio-node', '--ros-args', '-r', 'pointcloud_topic:=/points',
            '-r', 'imu_topic:=/imu', '-p', 'max_num_threads:=1']


def _walk(mount=None, every: int = 8):
    seq = simulate('vlp16', 'urban', 30, seed=5, name='walk', motion='handheld', imu_rate=200,
                   imu_mount=None if mount is None else mount_pose(mount))
    return sparse(seq, every) if every > 1 else seq


def _error(seq, values=None, pipeline='rko_lio') -> float:
    """RMS position error [m] from the first pose, in-process."""
    poses = replay_in_process(pipeline_for(pipeline), seq, values).trajectory.poses
    got = (np.linalg.inv(poses[0]) @ poses)[:, :3, 3]
    truth = (np.linalg.inv(seq.gt.poses[0]) @ seq.gt.poses)[:, :3, 3]
    return float(np.sqrt(((got - truth) ** 2).sum(axis=1).mean()))


def test_simulate_mounts_the_imu_and_writes_the_mount_on_tf_static(tmp_path):
    bag = tmp_path / 'rig'
    cli('simulate', str(bag), '--frames', '3', '--imu-rate', '100', '--imu-mount',
        ','.join(map(str, MOUNT)), check=True)
    seq = read_sequence(bag, carry='all')
    np.testing.assert_allclose(imu_to_lidar(seq), mount_pose(MOUNT), atol=1e-9)
    assert imu_to_lidar(replace(seq, carried=())) is None
    bad = cli('simulate', str(tmp_path / 'x'), '--imu-rate', '100', '--imu-mount', '1,2')
    assert bad.returncode == 2 and 'X,Y,Z,ROLL,PITCH,YAW' in bad.stderr
    assert not (tmp_path / 'x').exists()


@pytest.mark.parametrize('pipeline, every, worse', [
    ('rko_lio', 8, 2.0),
    pytest.param('genz_lio', 1, 2.0, marks=pytest.mark.slow),
    # LIO-SAM leans on its IMU less: 1.12x without the mount (measured)
    pytest.param('evalio:liosam', 4, 1.05, marks=pytest.mark.slow),
])
def test_lio_with_the_mount_tracks_as_with_the_imu_at_the_lidar(pipeline, every, worse):
    level = _error(_walk(every=every), pipeline=pipeline)
    rig = _walk(MOUNT, every)
    mounted = _error(rig, pipeline=pipeline)
    unmounted = _error(replace(rig, carried=()), pipeline=pipeline)  # taken as identity
    assert mounted <= 1.1 * level, (level, mounted)
    assert unmounted >= worse * level, (level, unmounted)


@pytest.mark.slow
def test_the_node_takes_the_mount_from_its_parameter(ros_node, tmp_path):
    """rko_lio_node with ``imu_to_lidar`` gives the in-process trajectory on the rig."""
    rig = _walk(MOUNT)
    value = ','.join(map(str, mount_value(mount_pose(MOUNT))))
    target = Target(ros_node, TargetConfig(
        node='/rko_lio_node', odom_topic='/rko_lio/odometry',
        command=[*RKO_NODE, '-p', f'imu_to_lidar:=[{value}]']),
        ros_environment(), tmp_path)
    target.start()
    try:
        player = LockstepPlayer(ros_node, '/points', '/rko_lio/odometry', scan_timeout_s=10.0)
        got = player.play(rig, alive=target.alive).trajectory.poses
    finally:
        target.stop()
    own = replay_in_process(pipeline_for('rko_lio'), rig,
                            {'max_num_threads': 1}).trajectory.poses
    assert np.abs(got[:, :3, 3] - own[:, :3, 3]).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize('mode', ['live', 'respawn'])
def test_a_tuner_run_hands_the_node_its_sequences_mount(ros_node, tmp_path, mode):
    """The bundled LIO node, given no ``imu_to_lidar``, runs each sequence with the mount on
    its /tf_static: the in-process trajectory on the rig; then, on a sequence without one,
    identity (not the last run's mount, in live mode)."""
    rig = _walk(MOUNT)
    cfg = TunerConfig(target=TargetConfig(node='/rko_lio_node', odom_topic='/rko_lio/odometry',
                                          command=RKO_NODE, mode=mode),
                      objective=ObjectiveConfig(metric='rpe'))
    target = Target(ros_node, cfg.target, ros_environment(), tmp_path)
    player = LockstepPlayer(ros_node, '/points', '/rko_lio/odometry', scan_timeout_s=10.0)
    evaluator = Evaluator(cfg, target, player)
    evaluator.begin()
    try:
        evaluator.describe()
        values = {'max_num_threads': 1}
        got = {name: evaluator.score(seq, values).trajectory.poses
               for name, seq in (('rig', rig), ('none', replace(rig, carried=())))}
    finally:
        target.stop()
    for name, seq in (('rig', rig), ('none', replace(rig, carried=()))):
        own = replay_in_process(pipeline_for('rko_lio'), seq, values).trajectory.poses
        assert np.abs(got[name][:, :3, 3] - own[:, :3, 3]).max() < 1e-6, name
