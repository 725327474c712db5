"""Read sequences and trajectories from rosbag2 (sqlite3, mcap) and ROS 1 bags, through
rosbags (written by :mod:`.bag_writer`)."""

import hashlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import StoragePlugin

from lidartune_ros.config.schema import BAG_STORAGES
from lidartune_ros.data import livox, pointcloud
from lidartune_ros.data.carried import RawTopic
from lidartune_ros.data.clouds import CloudFile
from lidartune_ros.data.conversions import checked_pose, stamp_ns
from lidartune_ros.data.ground_truth import GroundTruthSource, read_gt_file
from lidartune_ros.data.imu import IMU_TYPE, Imu
from lidartune_ros.data.integrity import check_sqlite, sqlite_path_ok
from lidartune_ros.data.sequence import Sequence, gt_at_scans
from lidartune_ros.data.tf_tree import TfTree, add_transforms
from lidartune_ros.data.trajectory import Trajectory, not_increasing_at
from lidartune_ros.data.typestore import (
    CLOUD_TYPE,
    POSE_TYPES,
    TF_TOPICS,
    TF_TYPE,
    TYPESTORE,
)
from lidartune_ros.errors import SequenceError

STORAGES = {name: StoragePlugin[name.upper()] for name in BAG_STORAGES}
MAX_RANGE_M = 5000.0  # farther than any LiDAR measures: a point beyond is damage


def open_bag(path: Path) -> AnyReader:
    if not path.exists():
        raise SequenceError(f'{path}: no such bag')
    for db in path.glob('*.db3') if path.is_dir() else [path] * (path.suffix == '.db3'):
        sqlite_path_ok(db)  # a path rosbags cannot open a SQLite bag under
    try:
        reader = AnyReader([path], default_typestore=TYPESTORE)
        reader.open()
    except AnyReaderError as err:
        raise SequenceError(f'{path}: cannot open bag: {err}') from None
    except Exception as err:  # noqa: BLE001 - sqlite/mcap/yaml errors of damaged bags
        raise SequenceError(f'{path}: damaged bag: {type(err).__name__}: {err}') from None
    return reader


def _connections(reader: AnyReader, path: Path, topic: str, types: Iterable[str]) -> list:
    types = tuple(types)
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        topics = ', '.join(sorted({c.topic for c in reader.connections})) or 'none'
        raise SequenceError(f'{path}: no topic {topic!r} in bag (topics: {topics})')
    if conns[0].msgtype not in types:
        raise SequenceError(f'{path}: topic {topic!r} has type {conns[0].msgtype}, '
                            f'expected {" or ".join(types)}')
    return conns


def _messages(reader: AnyReader, path: Path, conns: list) -> Iterator[Any]:
    """The messages of ``conns`` deserialized; a damaged part of the bag (a chunk failing
    its checksum, truncated storage) one SequenceError naming where it starts."""
    done, logged_ns = 0, None
    try:
        for conn, stamp, raw in reader.messages(connections=conns):
            logged_ns = stamp
            yield reader.deserialize(raw, conn.msgtype)
            done += 1
    except Exception as err:  # noqa: BLE001 - rosbags' ReaderError, sqlite's, the decoder's
        where = 'before its first message' if logged_ns is None else \
            f'after message {done} of {", ".join(sorted({c.topic for c in conns}))} ' \
            f'(logged at {logged_ns * 1e-9:.3f} s)'
        raise SequenceError(f'{path}: damaged bag {where}: {type(err).__name__}: {err}') \
            from None


def read_sequence(path: Path | str, cloud_topic: str = '/points',
                  ground_truth: GroundTruthSource | None = None,
                  name: str | None = None, cache: Path | None = None,
                  carry: str | list[str] = 'none') -> Sequence:
    """Read the scans of ``cloud_topic`` (stamped by their headers) and their ground truth.

    ``carry``: the other topics to replay beside the scans, ``all``, ``none`` or a list
    (never the ground truth's); the first IMU topic among them becomes ``Sequence.imu``.

    ``cache``: a folder where the scans are decoded once, scan by scan, into a
    :class:`CloudFile` that is read when they are replayed (a sequence of hours in the
    memory of one scan); reused while the bag is unchanged. Without it, they are held in
    memory.
    """
    path = Path(path)
    name = name or path.name
    file = None if cache is None or not path.exists() else \
        cache / f'{name}-{_bag_key(path, cloud_topic)}.points'
    cached = file is not None and file.with_suffix('.json').is_file()
    if not cached and path.exists():  # once, before the scans are decoded (a change of the
        check_sqlite(path)  # bag's files makes its cache anew), not at every resume
    reader = open_bag(path)
    try:
        conns = _connections(reader, path, cloud_topic, [CLOUD_TYPE, *livox.CUSTOM_TYPES])
        if cached:
            clouds = CloudFile(file)
            stamps_ns, frame_id = clouds.stamps_ns, clouds.frame_id
        else:
            frame = ['lidar']  # the scans' frame, as the decoder finds it
            scans = _decoded(reader, path, conns, cloud_topic, frame)
            if file is not None:
                clouds = CloudFile.write(file, scans, lambda: frame[0])
                stamps_ns = clouds.stamps_ns
            else:
                stamped = list(scans)
                clouds = tuple(c for _, c in stamped)
                stamps_ns = np.array([s for s, _ in stamped], dtype=np.int64)
            frame_id = frame[0]
        bad = not_increasing_at(stamps_ns)
        if bad is not None:
            if file is not None:  # a cache of scans that cannot be a sequence
                file.unlink()
                file.with_suffix('.json').unlink()
            raise SequenceError(f'{path}: scan stamps on {cloud_topic!r} are not increasing '
                                f'at scan {bad}')
        gt = None if ground_truth is None else _read_gt(reader, path, ground_truth, frame_id)
        imu, carried = _read_carried(reader, path, carry, {cloud_topic} | _gt_topics(ground_truth))
    finally:
        reader.close()
    if gt is not None:
        gt = gt_at_scans(f'{path}', gt, stamps_ns)
    return Sequence(name, stamps_ns, clouds, frame_id, gt, imu, carried)


def _gt_topics(source: GroundTruthSource | None) -> set[str]:
    """Topics that hold the ground truth: never replayed to the node."""
    if source is None:
        return set()
    return {'/tf'} if source.tf else {source.topic} if source.topic and not source.file else set()


def _read_carried(reader: AnyReader, path: Path, carry: str | list[str],
                  skip: set[str]) -> tuple[Imu | None, tuple[RawTopic, ...]]:
    """The IMU stream and the other topics that ``carry`` names."""
    present = sorted({c.topic for c in reader.connections} - skip)
    if carry == 'none':
        return None, ()
    if carry != 'all':
        missing = [t for t in carry if t not in present]
        if missing:
            raise SequenceError(f'{path}: replay.carry names {missing[0]!r}, which the bag '
                                f'does not hold (topics: {", ".join(present) or "none"})')
        present = [t for t in present if t in carry]
    imu, raws = None, []
    for topic in present:
        conns = [c for c in reader.connections if c.topic == topic]
        if imu is None and conns[0].msgtype == IMU_TYPE:
            imu = _read_imu(reader, path, topic, conns)
            continue
        stamps, payloads = [], []
        try:
            for conn, logged, raw in reader.messages(connections=conns):
                stamps.append(_header_stamp(reader.deserialize(raw, conn.msgtype), logged))
                payloads.append(bytes(raw))
        except Exception as err:  # noqa: BLE001 - truncated storage, unknown types
            raise SequenceError(f'{path}: cannot read {topic!r}: {type(err).__name__}: '
                                f'{err}') from None
        order = np.argsort(stamps, kind='stable')
        raws.append(RawTopic(topic, conns[0].msgtype, np.array(stamps)[order],
                             tuple(payloads[i] for i in order)))
    return imu, tuple(raws)


def _header_stamp(msg: Any, logged_ns: int) -> int:
    """A message's header stamp (a TFMessage's first transform's), else its log time."""
    header = getattr(msg, 'header', None)
    if header is None and getattr(msg, 'transforms', None):
        header = msg.transforms[0].header
    return stamp_ns(header.stamp) if header is not None else int(logged_ns)


def _read_imu(reader: AnyReader, path: Path, topic: str, conns: list) -> Imu:
    rows, frame = [], 'imu'
    for msg in _messages(reader, path, conns):
        w, a = msg.angular_velocity, msg.linear_acceleration
        rows.append((stamp_ns(msg.header.stamp), w.x, w.y, w.z, a.x, a.y, a.z))
        frame = msg.header.frame_id or frame
    table = np.array(rows, dtype=np.float64).reshape(-1, 7)
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    order = np.argsort(stamps, kind='stable')
    return Imu(stamps[order], table[order, 1:4], table[order, 4:7], frame, topic)


def _decoded(reader: AnyReader, path: Path, conns: list, topic: str,
             frame: list[str]) -> Iterator[tuple[int, np.ndarray]]:
    """(stamp, points) of every scan, as it comes; ``frame[0]`` becomes its frame id."""
    i = -1
    decode = livox.custom_to_array if conns[0].msgtype in livox.CUSTOM_TYPES else \
        pointcloud.cloud_to_array
    for i, msg in enumerate(_messages(reader, path, conns)):
        points = decode(msg)
        if not len(points):
            raise SequenceError(f'{path}: scan {i} on {topic!r} has no valid points')
        far = pointcloud.beyond(points, MAX_RANGE_M)
        if far:
            raise SequenceError(f'{path}: scan {i} on {topic!r} has {far[0]} points farther '
                                f'than {MAX_RANGE_M:g} m (up to {far[1]:.3g} m), which no '
                                f'LiDAR measures: a damaged bag?')
        frame[0] = msg.header.frame_id or frame[0]
        yield stamp_ns(msg.header.stamp), points
    if i < 0:
        raise SequenceError(f'{path}: topic {topic!r} has no messages')


def _bag_key(path: Path, topic: str) -> str:
    """16 hex digits naming a bag's decoded scans: its place, topic, files' sizes and times."""
    files = sorted(path.iterdir()) if path.is_dir() else [path]
    text = '|'.join([str(path.resolve()), topic] + [f'{f.name}:{f.stat().st_size}:'
                                                    f'{f.stat().st_mtime_ns}' for f in files])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_gt(reader: AnyReader, path: Path, source: GroundTruthSource,
             lidar_frame: str) -> Trajectory | None:
    """The ground truth of ``source`` in the LiDAR frame (file, then /tf, then a topic)."""
    body, tree = source.body_frame, None
    if source.file:
        gt = read_gt_file(source)
    elif source.tf:
        tree = read_tf_tree(reader, path)
        gt = tree.lookup(*source.tf)
        body = body or source.tf[1]
    elif source.optional and not any(c.topic == source.topic for c in reader.connections):
        return None
    elif source.topic:
        gt, child = _read_gt_topic(reader, path, source.topic)
        body = body or child
    else:
        return None
    mount = source.lidar_to_body
    if source.lidar_to_body_tf:
        if not body:
            raise SequenceError(f'{path}: ground_truth.lidar_to_body: which frame is the body? '
                                f'set ground_truth.lidar_to_body.body_frame')
        tree = tree or read_tf_tree(reader, path)  # one read of /tf for both lookups
        mount = tree.lookup(body, lidar_frame, static_only=True).poses[0]
    return gt if mount is None else Trajectory(gt.stamps_ns, gt.poses @ mount)


def read_tf_tree(reader: AnyReader, path: Path) -> TfTree:
    """Every transform on /tf and /tf_static of the bag."""
    tree = TfTree()
    conns = [c for c in reader.connections if c.topic in TF_TOPICS and c.msgtype == TF_TYPE]
    if not conns:
        raise SequenceError(f'{path}: no /tf or /tf_static ({TF_TYPE}) in the bag')
    for conn, _, raw in reader.messages(connections=conns):
        add_transforms(tree, reader.deserialize(raw, conn.msgtype), TF_TOPICS[conn.topic],
                       f'{path}: {conn.topic}')
    return tree


def read_trajectory(path: Path | str, topic: str) -> Trajectory:
    """Read poses (Odometry or PoseStamped) on ``topic`` of a bag as a trajectory.

    ``/tf:PARENT.CHILD`` (evo's form) looks ``PARENT <- CHILD`` up in /tf and /tf_static.
    """
    path = Path(path)
    reader = open_bag(path)
    try:
        if topic.startswith('/tf:'):
            parent, _, child = topic[len('/tf:'):].partition('.')
            return read_tf_tree(reader, path).lookup(parent, child)
        return _read_gt_topic(reader, path, topic)[0]
    finally:
        reader.close()


def _read_gt_topic(reader: AnyReader, path: Path, topic: str) -> tuple[Trajectory, str]:
    """The poses on ``topic`` and their child frame ('' for PoseStamped)."""
    stamps, poses, child = [], [], ''
    for msg in _messages(reader, path, _connections(reader, path, topic, POSE_TYPES)):
        pose = msg.pose.pose if hasattr(msg.pose, 'pose') else msg.pose
        stamps.append(stamp_ns(msg.header.stamp))
        poses.append(checked_pose(pose.position, pose.orientation, f'{path}: {topic}'))
        child = getattr(msg, 'child_frame_id', '') or child
    if not poses:
        raise SequenceError(f'{path}: ground-truth topic {topic!r} has no messages')
    return Trajectory(np.array(stamps, dtype=np.int64), np.array(poses)), child
