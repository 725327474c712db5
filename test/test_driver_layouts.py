"""Per-point time from every common driver's layout (``driver_layouts``), and fields that
cannot be a scan's times registered without deskew."""

from dataclasses import replace

import numpy as np
import pytest
from driver_layouts import LAYOUTS, at_our_time, driver_message, driver_scan, write_driver_bag

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.pipelines import pipeline_for
from lidartune_ros.pipelines.target import replay_in_process

from conftest import first_fast, sparse


@pytest.fixture(scope='module')
def walk(imu_seq):
    """A handheld walk with IMU, sparse, stamped in our decade (absolute fields need it)."""
    return at_our_time(sparse(imu_seq))


def _decoded(cloud, stamp, layout):
    points, msg_stamp = driver_scan(cloud, stamp, layout)
    return pointcloud.cloud_to_array(driver_message(points, msg_stamp)), msg_stamp


@pytest.mark.parametrize('driver', LAYOUTS)
def test_each_layouts_times_are_the_points_firing_times(walk, driver):
    layout = LAYOUTS[driver]
    for cloud, stamp in zip(walk.clouds[:3], walk.stamps_ns[:3]):
        points, msg_stamp = _decoded(cloud, int(stamp), layout)
        assert points.dtype.itemsize == layout.point_step
        lay = point_time.layout(points)
        assert (lay.field, lay.absolute) == (layout.time_field, layout.absolute)
        times, why = point_time.point_times(points, msg_stamp)
        assert why == ''
        fired = int(stamp) + np.round(cloud['t'].astype(np.float64) * 1e9)
        if layout.organised:  # a row per ring: the points ring by ring
            fired = fired[np.argsort(cloud['ring'], kind='stable')]
        got = point_time.absolute_times_ns(times, msg_stamp)
        assert np.abs(got - fired).max() <= 1000  # 1 us: float64's steps at absolute ns
        assert abs(point_time.sweep_ns(points) - (fired.max() - fired.min())) <= 1000


def _error(poses, gt):
    """RMS position error [m] of ``poses`` against ``gt``, both from their first pose."""
    got = (np.linalg.inv(poses[0]) @ poses)[:, :3, 3]
    truth = (np.linalg.inv(gt[0]) @ gt)[:, :3, 3]
    return float(np.sqrt(((got - truth) ** 2).sum(axis=1).mean()))


@pytest.fixture(scope='module')
def rko_lio_errors(walk):
    """RKO-LIO's error on the simulator's own layout, deskew on and off."""
    return {deskew: _error(replay_in_process(pipeline_for('rko_lio'), walk, {'deskew': deskew})
                           .trajectory.poses, walk.gt.poses) for deskew in (True, False)}


@pytest.mark.parametrize('driver', first_fast(*LAYOUTS, keep=2))
def test_each_layout_deskews_as_the_simulators_own(tmp_path, walk, rko_lio_errors, driver):
    """Deskew on, through both pipelines: KISS-ICP's trajectory is the one from the simulator's
    layout (its points in the same order: ring by ring where the driver organises them);
    RKO-LIO's, which tiny time differences move (200 ns of jitter: 3 cm), is as close to the
    truth, and closer than without deskew."""
    layout = LAYOUTS[driver]
    seq = read_sequence(write_driver_bag(tmp_path / driver, walk, layout), carry='all')
    assert len(seq) == len(walk) and seq.imu is not None
    own = walk
    if layout.organised:
        own = replace(walk, clouds=tuple(c[np.argsort(c['ring'], kind='stable')]
                                         for c in walk.clouds))
    kiss = {'data.deskew': True}
    expected = replay_in_process(pipeline_for('kiss'), own, kiss).trajectory.poses
    got = replay_in_process(pipeline_for('kiss'), seq, kiss).trajectory.poses
    assert np.abs(got[:, :3, 3] - expected[:, :3, 3]).max() < 5e-3  # float64 s: 0.24 us steps
    lio = _error(replay_in_process(pipeline_for('rko_lio'), seq, {'deskew': True})
                 .trajectory.poses, walk.gt.poses)
    assert lio <= 1.2 * rko_lio_errors[True] and lio < 0.75 * rko_lio_errors[False]


def _with_time(cloud, name, dtype, values):
    out = np.zeros(len(cloud), [('x', '<f4'), ('y', '<f4'), ('z', '<f4'), (name, dtype)])
    for axis in 'xyz':
        out[axis] = cloud[axis]
    out[name] = values
    return out


STAMP = 1_734_000_000 * 10**9


@pytest.mark.parametrize('name, dtype, values, why', [
    ('time', '<f4', lambda n: np.linspace(0.0, 2.5, n), "'time' spans 2.5 s"),
    ('t', '<f8', lambda n: np.where(np.arange(n) == 3, np.nan, 0.05), "'t' has NaN"),
    ('timestamp', '<f8', lambda n: (STAMP + 7e9 + np.linspace(0, 1e8, n)),
     "'timestamp' holds absolute times +7.05 s from the scan's stamp"),
    ('timestamp', '<f8', lambda n: STAMP * 1e-9 - 30.0 + np.linspace(0, 0.1, n),
     "absolute times -30 s"),
    ('t', '<u4', lambda n: np.full(n, 7), "'t' spans no time"),
])
def test_a_field_that_cannot_be_a_scans_times_is_named_and_left_out(small_seq, name, dtype,
                                                                     values, why):
    cloud = small_seq.clouds[0]
    points = _with_time(cloud, name, dtype, values(len(cloud)))
    times, reason = point_time.point_times(points, STAMP)
    assert len(times) == 0 and why in reason


def test_a_livox_sweep_read_the_old_way_would_have_been_garbage(walk):
    """The float64 absolute-ns layout: before, its times were scaled as seconds (7.5e18 off)."""
    points, stamp = _decoded(walk.clouds[0], int(walk.stamps_ns[0]), LAYOUTS['livox'])
    times, _ = point_time.point_times(points, stamp)
    assert -0.11 < times.min() < times.max() <= 0.0


@pytest.mark.parametrize('driver', LAYOUTS)
def test_reversed_copies_mirror_each_layouts_times_about_their_new_stamps(tmp_path, walk, driver):
    from lidartune_ros.data.augment import reverse
    seq = read_sequence(write_driver_bag(tmp_path / driver, walk, LAYOUTS[driver]))
    rev = reverse(seq)
    n = len(seq)
    for i in (0, n // 2, n - 1):
        before, _ = point_time.point_times(seq.clouds[n - 1 - i], int(seq.stamps_ns[n - 1 - i]))
        after, why = point_time.point_times(rev.clouds[i], int(rev.stamps_ns[i]))
        assert why == ''
        np.testing.assert_allclose(after, before.min() + before.max() - before, atol=1e-6)


_ROS_ARGS = ['--ros-args', '-r', 'pointcloud_topic:=/points']
NODES = {  # pipeline: its node, command (one thread: reproducible), odometry, in-process values
    'kiss': ('/kiss_icp_node',
             ['lidartune', 'kiss-icp-node', *_ROS_ARGS, '-p', 'registration.max_num_threads:=1',
              '-p', 'data.deskew:=true'],
             '/kiss/odometry', {'registration.max_num_threads': 1, 'data.deskew': True}),
    'rko_lio': ('/rko_lio_node',
                ['lidartune', 'rko-lio-node', *_ROS_ARGS, '-r', 'imu_topic:=/imu',
                 '-p', 'max_num_threads:=1', '-p', 'deskew:=true'],
                '/rko_lio/odometry', {'max_num_threads': 1, 'deskew': True}),
}


@pytest.mark.slow
@pytest.mark.parametrize('pipeline', sorted(NODES))
def test_each_layout_through_the_bundled_node_is_the_in_process_trajectory(
        tmp_path, walk, ros_node, pipeline):
    """One started node, every driver's layout replayed through it with deskew on: the
    node's trajectory is the pipeline's in process on the same bag (the node decodes the
    layout itself)."""
    from lidartune_ros.config import TargetConfig
    from lidartune_ros.ros.environment import ros_environment
    from lidartune_ros.ros.replay import LockstepPlayer
    from lidartune_ros.ros.target import Target
    name, command, odom, values = NODES[pipeline]
    target = Target(ros_node, TargetConfig(node=name, odom_topic=odom, command=command),
                    ros_environment(), tmp_path)
    target.start()
    try:
        player = LockstepPlayer(ros_node, '/points', odom, scan_timeout_s=10.0)
        for driver, layout in LAYOUTS.items():
            seq = read_sequence(write_driver_bag(tmp_path / driver, walk, layout), carry='all')
            target.reset()
            got = player.play(seq, alive=target.alive).trajectory.poses
            own = replay_in_process(pipeline_for(pipeline), seq, values).trajectory.poses
            assert got.shape == own.shape, driver
            assert np.abs(got[:, :3, 3] - own[:, :3, 3]).max() < 1e-6, driver
    finally:
        target.stop()
