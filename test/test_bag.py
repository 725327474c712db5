"""rosbag2 read/write: lossless round trips, ground truth, and clear errors on bad bags."""

import shutil
from dataclasses import replace

import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

from lidartune_ros.data.bag import read_sequence, read_trajectory
from lidartune_ros.data.bag_writer import ROSBAGS_MSGS, cloud_message, write_sequence
from lidartune_ros.data.ground_truth import GroundTruthSource
from lidartune_ros.data.trajectory import Trajectory, write_tum
from lidartune_ros.data.typestore import CLOUD_TYPE, TYPESTORE
from lidartune_ros.errors import SequenceError

GT = GroundTruthSource(topic='/ground_truth')


def _with_extra_topic(path, seq):
    """A bag with the sequence plus a /chatter topic."""
    src = write_sequence(path.with_name(path.name + '_src'), seq)
    extra = path.with_name(path.name + '_extra')
    with Writer(extra, version=9) as writer:
        conn = writer.add_connection('/chatter', String.__msgtype__, typestore=TYPESTORE)
        for i in range(3):
            writer.write(conn, 10 + i, TYPESTORE.serialize_cdr(String(data=f'hi {i}'),
                                                               String.__msgtype__))
    return src, extra


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_round_trip_is_lossless_and_carries_other_topics(tmp_path, small_seq, storage):
    seq = replace(small_seq, clouds=small_seq.clouds[:5], stamps_ns=small_seq.stamps_ns[:5],
                  gt=Trajectory(small_seq.gt.stamps_ns[:5], small_seq.gt.poses[:5]))
    _, extra = _with_extra_topic(tmp_path / 'x', seq)
    out = write_sequence(tmp_path / 'out', seq, storage=storage, carry_from=extra)
    back = read_sequence(out, ground_truth=GT)
    assert np.array_equal(back.stamps_ns, seq.stamps_ns)
    for a, b in zip(back.clouds, seq.clouds):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    np.testing.assert_allclose(back.gt.poses, seq.gt.poses, atol=1e-9)
    assert not list(tmp_path.glob('.out*')), 'staging directory left behind'
    from rosbags.highlevel import AnyReader
    with AnyReader([out], default_typestore=TYPESTORE) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    assert topics == {'/points': 5, '/ground_truth': 5, '/chatter': 3}


def test_ground_truth_from_tum_file_is_interpolated_to_scan_stamps(tmp_path, small_seq):
    bag = write_sequence(tmp_path / 'b', replace(small_seq, gt=None))
    keep = np.r_[0:len(small_seq):3, len(small_seq) - 1]
    write_tum(tmp_path / 'gt.tum', Trajectory(small_seq.gt.stamps_ns[keep],
                                              small_seq.gt.poses[keep]))
    seq = read_sequence(bag, ground_truth=GroundTruthSource(file=tmp_path / 'gt.tum'))
    np.testing.assert_array_equal(seq.gt.stamps_ns, small_seq.stamps_ns)
    error = np.linalg.norm(seq.gt.positions - small_seq.gt.positions, axis=1)
    assert error[keep].max() < 1e-6 and 0 < error.max() < 0.1  # smooth path: lerp is close


def test_read_trajectory_from_bag(small_bag, small_seq):
    traj = read_trajectory(small_bag, '/ground_truth')
    np.testing.assert_allclose(traj.poses, small_seq.gt.poses, atol=1e-9)


def _message(err) -> str:
    return str(err.value)


def test_missing_bag(tmp_path):
    with pytest.raises(SequenceError, match='no such bag'):
        read_sequence(tmp_path / 'nope')


def test_unknown_topic_lists_the_topics(small_bag):
    with pytest.raises(SequenceError) as err:
        read_sequence(small_bag, '/velodyne_points')
    assert "/velodyne_points" in _message(err) and '/points' in _message(err)


def test_wrong_message_type(small_bag):
    with pytest.raises(SequenceError, match='has type nav_msgs/msg/Odometry'):
        read_sequence(small_bag, '/ground_truth')


def test_corrupt_metadata(tmp_path, small_bag):
    bag = tmp_path / 'bad'
    shutil.copytree(small_bag, bag)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed')
    with pytest.raises(SequenceError, match=str(bag)):
        read_sequence(bag)


def test_truncated_db3(tmp_path, small_bag):
    bag = tmp_path / 'trunc'
    shutil.copytree(small_bag, bag)
    db = next(bag.glob('*.db3'))
    db.write_bytes(db.read_bytes()[:len(db.read_bytes()) // 3])
    with pytest.raises(SequenceError, match='bag'):
        read_sequence(bag)


def test_non_increasing_header_stamps(tmp_path, small_seq):
    """Receive order is fine, but header stamps go backwards: the scans are unusable."""
    bag = tmp_path / 'stamps'
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection('/points', CLOUD_TYPE, typestore=TYPESTORE)
        for i, stamp in enumerate([3, 2, 5]):
            msg = cloud_message(small_seq.clouds[i], stamp * 10**8, 'lidar', ROSBAGS_MSGS)
            writer.write(conn, i + 1, TYPESTORE.serialize_cdr(msg, CLOUD_TYPE))
    with pytest.raises(SequenceError, match='not increasing at scan 1'):
        read_sequence(bag)


def test_ground_truth_not_covering_the_scans(tmp_path, small_seq):
    short = Trajectory(small_seq.gt.stamps_ns[:10], small_seq.gt.poses[:10])
    write_tum(tmp_path / 'gt.tum', short)
    with pytest.raises(SequenceError, match='ground truth covers'):
        read_sequence(write_sequence(tmp_path / 'b', replace(small_seq, gt=None)),
                      ground_truth=GroundTruthSource(file=tmp_path / 'gt.tum'))


def test_refuses_to_overwrite(small_bag, small_seq):
    with pytest.raises(SequenceError, match='already exists'):
        write_sequence(small_bag, small_seq)


def _tf(parent: str, child: str, stamp: int, pose: np.ndarray):
    from scipy.spatial.transform import Rotation
    m = ROSBAGS_MSGS
    qx, qy, qz, qw = Rotation.from_matrix(pose[:3, :3]).as_quat()
    sec, nsec = divmod(int(stamp), 1_000_000_000)
    return m.TransformStamped(
        header=m.Header(stamp=m.Time(sec=sec, nanosec=nsec), frame_id=parent),
        child_frame_id=child, transform=m.Transform(
            translation=m.Vector3(x=pose[0, 3], y=pose[1, 3], z=pose[2, 3]),
            rotation=m.Quaternion(x=qx, y=qy, z=qz, w=qw)))


def _bag_with_tf(path, seq, mount: np.ndarray, odom_in_map: np.ndarray):
    """/points in frame velodyne; /tf map->odom (3 samples), odom->base_link (every scan);
    /tf_static base_link->velodyne = ``mount``; the truth is ``seq.gt`` (map <- velodyne)."""
    tf_type = 'tf2_msgs/msg/TFMessage'
    message = TYPESTORE.types[tf_type]
    lidar = replace(seq, gt=None, frame_id='velodyne')
    extra = path.with_name(path.name + '_tf')
    body = seq.gt.poses @ np.linalg.inv(mount)
    with Writer(extra, version=9) as writer:
        tf = writer.add_connection('/tf', tf_type, typestore=TYPESTORE)
        static = writer.add_connection('/tf_static', tf_type, typestore=TYPESTORE)
        writer.write(static, 1, TYPESTORE.serialize_cdr(
            message(transforms=[_tf('base_link', 'velodyne', 0, mount)]), tf_type))
        for i, stamp in enumerate(seq.stamps_ns):
            tfs = [_tf('odom', 'base_link', stamp, np.linalg.inv(odom_in_map) @ body[i])]
            if i % 10 == 0:
                tfs.append(_tf('/map', 'odom', stamp, odom_in_map))  # ROS 1 style: leading /
            writer.write(tf, int(stamp), TYPESTORE.serialize_cdr(message(transforms=tfs),
                                                                 tf_type))
    return write_sequence(path, lidar, carry_from=extra), body


def test_ground_truth_from_tf_moved_onto_the_lidar(tmp_path, small_seq):
    from scipy.spatial.transform import Rotation

    from lidartune_ros.config import parse_config
    from lidartune_ros.data.ground_truth import ground_truth_source
    mount = np.eye(4)
    mount[:3, :3] = Rotation.from_euler('xyz', [0.0, 0.05, 0.1]).as_matrix()
    mount[:3, 3] = [1.2, 0.0, 1.5]
    odom_in_map = np.eye(4)
    odom_in_map[:3, 3] = [3.0, -1.0, 0.0]
    bag, body = _bag_with_tf(tmp_path / 'tf', small_seq, mount, odom_in_map)
    np.testing.assert_allclose(read_trajectory(bag, '/tf:map.base_link').poses, body,
                               atol=1e-6)  # evo's form
    np.testing.assert_allclose(read_trajectory(bag, '/tf:base_link.map').poses,
                               np.linalg.inv(body), atol=1e-6)  # the path walked backwards
    for mounting in ({'tf_static': True}, {'xyz': [1.2, 0.0, 1.5], 'rpy': [0.0, 0.05, 0.1]}):
        cfg = parse_config({'data': {'train': [str(bag)], 'ground_truth': {
            'tf': {'parent': 'map', 'child': 'base_link'}, 'lidar_to_body': mounting}}})
        seq = read_sequence(bag, ground_truth=ground_truth_source(cfg))
        assert seq.frame_id == 'velodyne'
        np.testing.assert_allclose(seq.gt.poses, small_seq.gt.poses, atol=1e-6)
    without = read_sequence(bag, ground_truth=GroundTruthSource(tf=('map', 'base_link')))
    assert np.abs(without.gt.positions - small_seq.gt.positions).max() > 1.0
    with pytest.raises(SequenceError, match="no transform from 'map' to 'base_footprint'"):
        read_sequence(bag, ground_truth=GroundTruthSource(tf=('map', 'base_footprint')))


def _noise_into(file, at_byte: int, size: int = 200_000) -> None:
    """Random bytes written over ``file`` from ``at_byte`` (as ``dd conv=notrunc`` does)."""
    with open(file, 'r+b') as f:
        f.seek(at_byte)
        f.write(np.random.default_rng(0).bytes(size))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_bag_damaged_inside_is_refused_naming_the_damage(tmp_path, small_seq, storage):
    bag = write_sequence(tmp_path / 'bag', small_seq, storage=storage)
    assert len(read_sequence(bag)) == len(small_seq)  # as written: its checks pass
    (file,) = [f for f in bag.iterdir() if f.suffix in ('.mcap', '.db3')]
    _noise_into(file, file.stat().st_size // 3)  # inside a chunk, or a table's pages
    needle = 'Chunk checksum mismatch' if storage == 'mcap' else 'SQLite finds'
    with pytest.raises(SequenceError, match=f'damaged bag.*{needle}'):
        read_sequence(bag)


def test_points_beyond_any_lidar_range_are_refused(tmp_path, small_seq):
    clouds = [c.copy() for c in small_seq.clouds]
    clouds[6]['x'][:3] = [3.4e38, 2e4, 6e3]  # what random bytes in a float32 look like
    bag = write_sequence(tmp_path / 'far', replace(small_seq, clouds=tuple(clouds)))
    with pytest.raises(SequenceError, match=r'scan 6 on .* has 3 points farther than 5000 m '
                                            r'\(up to 3.4e\+38 m\)'):
        read_sequence(bag)
