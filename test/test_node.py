"""The bundled KISS-ICP node, driven through real ROS services from another process."""

import time
from dataclasses import replace

import numpy as np
import pytest

from lidartune_ros.config import TargetConfig
from lidartune_ros.data.conversions import pose_matrix
from lidartune_ros.errors import NodeError
from lidartune_ros.ros.environment import is_loopback_environment, ros_environment
from lidartune_ros.ros.replay import LockstepPlayer
from lidartune_ros.ros.target import Target

from conftest import NODE_COMMAND, wait_for

pytestmark = pytest.mark.xdist_group('kiss_icp_node')  # one worker starts the node once


@pytest.fixture(scope='module')
def target(ros_node, tmp_path_factory):
    cfg = TargetConfig(node='/kiss_icp_node', command=NODE_COMMAND)
    target = Target(ros_node, cfg, ros_environment(), tmp_path_factory.mktemp('node'))
    target.start()
    yield target
    target.stop()


@pytest.fixture(scope='module')
def player(ros_node):
    return LockstepPlayer(ros_node, '/points', '/kiss/odometry', scan_timeout_s=10.0)


def test_node_process_runs_with_the_loopback_environment(target):
    environ = (f'/proc/{target.process.proc.pid}/environ')
    with open(environ, 'rb') as f:
        env = dict(item.split('=', 1) for item in f.read().decode().split('\0') if '=' in item)
    assert is_loopback_environment(env)


def test_parameters_are_described_with_ranges(target):
    info = target.describe()
    for name in ('data.max_range', 'data.min_range', 'data.deskew', 'mapping.voxel_size',
                 'mapping.max_points_per_voxel', 'adaptive_threshold.initial_threshold',
                 'adaptive_threshold.min_motion_th', 'registration.max_num_iterations',
                 'registration.convergence_criterion', 'registration.max_num_threads',
                 'base_frame', 'lidar_odom_frame'):
        assert name in info, name
    voxel = info['mapping.voxel_size']
    assert voxel.type == 'double' and voxel.value == 1.0 and voxel.low < 1.0 < voxel.high
    assert info['mapping.max_points_per_voxel'].type == 'integer'
    assert info['mapping.max_points_per_voxel'].low is not None
    assert info['data.deskew'].type == 'bool' and info['base_frame'].read_only
    assert info['registration.max_num_threads'].value == 1  # from the command line


def test_bad_values_are_rejected_with_a_reason(target):
    with pytest.raises(NodeError, match='min_range must be below'):
        target.set({'data.max_range': 10.0, 'data.min_range': 20.0})
    with pytest.raises(NodeError, match='rejected'):
        target.set({'mapping.voxel_size': 50.0})  # outside the declared range
    assert target.get(['mapping.voxel_size'])['mapping.voxel_size'] == 1.0


def test_one_odometry_per_cloud_with_the_same_stamps(target, player, small_seq):
    target.reset()
    result = player.play(small_seq, alive=target.alive)
    assert result.n_missing == 0
    assert np.array_equal(result.trajectory.stamps_ns, small_seq.stamps_ns)
    gt = small_seq.gt.relative_to_first()
    end_error = np.linalg.norm(result.trajectory.positions[-1] - gt.positions[-1])
    assert end_error < 0.05 * np.linalg.norm(gt.positions[-1])


def test_the_odometry_is_published_on_tf(target, player, small_seq, ros_node):
    tf2_msgs = pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs: run scripts/tf2_msgs')
    got = []
    sub = ros_node.create_subscription(tf2_msgs.TFMessage, '/tf', got.append, 100)
    try:
        assert wait_for(lambda: ros_node.executor.spin_once(timeout_sec=0.05)
                        or sub.get_publisher_count() > 0, 10.0, 0.0), 'no /tf publisher'
        target.reset()
        result = player.play(small_seq, alive=target.alive)
        wait_for(lambda: ros_node.executor.spin_once(timeout_sec=0.05)
                 or len(got) >= len(small_seq), 5.0, 0.0)
    finally:
        ros_node.destroy_subscription(sub)
    assert len(got) == len(small_seq)
    for msg, stamp, pose in zip(got, small_seq.stamps_ns, result.trajectory.poses):
        (tf,) = msg.transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ('odom_lidar', small_seq.frame_id)
        assert tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec == stamp
        assert pose_matrix(tf.transform.translation, tf.transform.rotation) == \
            pytest.approx(pose, abs=1e-9)


def test_pipelined_replay_gives_the_same_trajectory(target, player, small_seq):
    runs = {}
    for window in (1, 2, 4):
        target.reset()
        runs[window] = player.play(small_seq, alive=target.alive, window=window)
        assert runs[window].n_missing == 0
        assert len(runs[window].scan_times_s) == len(small_seq)
    for window in (2, 4):  # same clouds, same order: the node computes the same poses
        np.testing.assert_allclose(runs[window].trajectory.poses, runs[1].trajectory.poses,
                                   atol=1e-9)


def test_set_and_reset_changes_behaviour(target, player, small_seq):
    short = replace(small_seq, stamps_ns=small_seq.stamps_ns[:12], clouds=small_seq.clouds[:12],
                    gt=None)
    target.set({'mapping.voxel_size': 1.0})
    target.reset()
    base = player.play(short, alive=target.alive).trajectory
    target.set({'mapping.voxel_size': 3.0})
    same = player.play(short, alive=target.alive).trajectory  # no reset yet: continues
    target.reset()
    coarse = player.play(short, alive=target.alive).trajectory
    assert not np.allclose(coarse.poses, base.poses, atol=1e-6)
    assert not np.allclose(same.poses[0], base.poses[0], atol=1e-3)  # map kept, not reset
    target.set({'mapping.voxel_size': 1.0})
    target.reset()
    again = player.play(short, alive=target.alive).trajectory
    np.testing.assert_allclose(again.poses, base.poses, atol=1e-9)  # reset restores it


def test_rate_mode_replays_at_the_recorded_pace(target, player, small_seq):
    target.reset()
    start = time.perf_counter()
    result = player.play_rate(small_seq, rate=1.0, alive=target.alive)
    took = time.perf_counter() - start
    span = (small_seq.stamps_ns[-1] - small_seq.stamps_ns[0]) * 1e-9
    assert took >= span
    assert result.n_missing <= 1 and len(result.trajectory) >= len(small_seq) - 1
