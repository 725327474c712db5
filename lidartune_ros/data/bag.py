"""Read and write sequences as rosbag2 (sqlite3, mcap) or ROS 1 bags, through rosbags."""

import hashlib
import shutil
from collections.abc import Iterable, Iterator
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lidartune_ros.data import pointcloud
from lidartune_ros.data.carried import RawTopic
from lidartune_ros.data.clouds import CloudFile
from lidartune_ros.data.conversions import pose_matrix, position_quaternion, sec_nanosec, stamp_ns
from lidartune_ros.data.ground_truth import GroundTruthSource, read_gt_file
from lidartune_ros.data.imu import IMU_TYPE, Imu
from lidartune_ros.data.integrity import check_sqlite, seal_mcap, sqlite_path_ok
from lidartune_ros.data.sequence import Sequence, gt_at_scans
from lidartune_ros.data.tf_tree import TfTree
from lidartune_ros.data.trajectory import Trajectory, not_increasing_at
from lidartune_ros.errors import SequenceError

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
CLOUD_TYPE = 'sensor_msgs/msg/PointCloud2'
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
POSE_TYPES = (ODOMETRY_TYPE, 'geometry_msgs/msg/PoseStamped',
              'geometry_msgs/msg/PoseWithCovarianceStamped')
STORAGES = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}


TF_TYPE = 'tf2_msgs/msg/TFMessage'
MAX_RANGE_M = 5000.0  # farther than any LiDAR measures: a point beyond is damage
TF_TOPICS = {'/tf': False, '/tf_static': True}  # topic: is static


def _open(path: Path) -> AnyReader:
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
    reader = _open(path)
    try:
        conns = _connections(reader, path, cloud_topic, [CLOUD_TYPE])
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
    for i, msg in enumerate(_messages(reader, path, conns)):
        points = pointcloud.cloud_to_array(msg)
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
        for tf in reader.deserialize(raw, conn.msgtype).transforms:
            pose = _pose(tf.transform.translation, tf.transform.rotation,
                         f'{path}: {conn.topic} {tf.child_frame_id}')
            tree.add(tf.header.frame_id, tf.child_frame_id, stamp_ns(tf.header.stamp), pose,
                     TF_TOPICS[conn.topic])
    return tree


def _pose(position: Any, q: Any, where: str) -> np.ndarray:
    pose = pose_matrix(position, q)
    if pose is None:
        raise SequenceError(f'{where}: invalid quaternion {[q.x, q.y, q.z, q.w]}')
    return pose


def read_trajectory(path: Path | str, topic: str) -> Trajectory:
    """Read poses (Odometry or PoseStamped) on ``topic`` of a bag as a trajectory.

    ``/tf:PARENT.CHILD`` (evo's form) looks ``PARENT <- CHILD`` up in /tf and /tf_static.
    """
    path = Path(path)
    reader = _open(path)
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
        poses.append(_pose(pose.position, pose.orientation, f'{path}: {topic}'))
        child = getattr(msg, 'child_frame_id', '') or child
    if not poses:
        raise SequenceError(f'{path}: ground-truth topic {topic!r} has no messages')
    return Trajectory(np.array(stamps, dtype=np.int64), np.array(poses)), child


def cloud_message(points: np.ndarray, stamp: int, frame_id: str, msgs: Any) -> Any:
    """A PointCloud2 (of the ``msgs`` namespace: rosbags types) holding ``points``."""
    fields = [msgs.PointField(name=n, offset=o, datatype=d, count=c)
              for n, o, d, c in pointcloud.point_fields(points.dtype)]
    step = points.dtype.itemsize
    return msgs.PointCloud2(
        header=_header(stamp, frame_id, msgs), height=1, width=len(points), fields=fields,
        is_bigendian=pointcloud.is_bigendian(points.dtype), point_step=step,
        row_step=step * len(points),
        data=np.frombuffer(np.ascontiguousarray(points).tobytes(), dtype=np.uint8),
        is_dense=True)


def static_transform(parent: str, child: str, pose: np.ndarray, stamp: int) -> RawTopic:
    """/tf_static holding ``parent <- child`` = ``pose``, serialized for a bag or a replay."""
    (x, y, z), (qx, qy, qz, qw) = position_quaternion(pose)
    msgs = ROSBAGS_MSGS
    tf = TYPESTORE.types['geometry_msgs/msg/TransformStamped'](
        header=_header(stamp, parent, msgs), child_frame_id=child,
        transform=TYPESTORE.types['geometry_msgs/msg/Transform'](
            translation=msgs.Vector3(x=x, y=y, z=z),
            rotation=msgs.Quaternion(x=qx, y=qy, z=qz, w=qw)))
    data = TYPESTORE.serialize_cdr(TYPESTORE.types[TF_TYPE](transforms=[tf]), TF_TYPE)
    return RawTopic('/tf_static', TF_TYPE, np.array([stamp]), (bytes(data),))


def imu_message(imu: Imu, index: int, msgs: Any) -> Any:
    """Message ``index`` of ``imu`` as a sensor_msgs/Imu of the ``msgs`` namespace (rosbags
    types); its orientation unknown (covariance[0] = -1, as the message defines)."""
    w, a = imu.angular_velocity[index], imu.linear_acceleration[index]
    return msgs.Imu(
        header=_header(int(imu.stamps_ns[index]), imu.frame_id, msgs),
        orientation=msgs.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.array([-1.0] + [0.0] * 8),
        angular_velocity=msgs.Vector3(x=w[0], y=w[1], z=w[2]),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=msgs.Vector3(x=a[0], y=a[1], z=a[2]),
        linear_acceleration_covariance=np.zeros(9))


def odometry_message(pose: np.ndarray, stamp: int, frame_id: str, child: str, msgs: Any) -> Any:
    """A nav_msgs/Odometry of the pose ``pose``."""
    (x, y, z), (qx, qy, qz, qw) = position_quaternion(pose)
    p = msgs.Pose(position=msgs.Point(x=x, y=y, z=z),
                  orientation=msgs.Quaternion(x=qx, y=qy, z=qz, w=qw))
    twist = msgs.Twist(linear=msgs.Vector3(x=0.0, y=0.0, z=0.0),
                       angular=msgs.Vector3(x=0.0, y=0.0, z=0.0))
    return msgs.Odometry(
        header=_header(stamp, frame_id, msgs), child_frame_id=child,
        pose=msgs.PoseWithCovariance(pose=p, covariance=np.zeros(36)),
        twist=msgs.TwistWithCovariance(twist=twist, covariance=np.zeros(36)))


def _header(stamp: int, frame_id: str, msgs: Any) -> Any:
    sec, nanosec = sec_nanosec(stamp)
    return msgs.Header(stamp=msgs.Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


class _RosbagsTypes:
    """Message classes of the rosbags typestore, by short name."""

    def __getattr__(self, name: str) -> Any:
        for package in ('sensor_msgs', 'nav_msgs', 'geometry_msgs', 'std_msgs',
                        'builtin_interfaces'):
            key = f'{package}/msg/{name}'
            if key in TYPESTORE.types:
                return TYPESTORE.types[key]
        raise AttributeError(name)


ROSBAGS_MSGS = _RosbagsTypes()


def write_sequence(path: Path | str, seq: Sequence, *, cloud_topic: str = '/points',
                   gt_topic: str = '/ground_truth', storage: str = 'sqlite3',
                   carry_from: Path | str | None = None, world_frame: str = 'map') -> Path:
    """Write ``seq`` (its IMU and carried topics too) as a rosbag2; the other topics of bag
    ``carry_from`` are copied over.

    Writes into a temporary sibling directory and renames it, so a failure leaves nothing.
    """
    path = Path(path)
    if storage not in STORAGES:
        raise SequenceError(f'storage must be one of {", ".join(STORAGES)}, but got {storage!r}')
    if path.exists():
        raise SequenceError(f'{path}: already exists; refusing to overwrite a bag')
    if storage == 'sqlite3':
        sqlite_path_ok(path)
    staging = path.with_name(f'.{path.name}.partial')
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    tmp = staging / path.name  # storage files are named after the bag directory
    try:
        with Writer(tmp, version=9, storage_plugin=STORAGES[storage]) as writer:
            records = _sequence_records(writer, seq, cloud_topic, gt_topic, world_frame)
            if carry_from is not None:
                written = {cloud_topic, gt_topic, *(t.topic for t in seq.carried)}
                written |= set() if seq.imu is None else {seq.imu.topic}
                records = chain(records, _carried_records(writer, Path(carry_from), written))
            for conn, ts, data in records:
                writer.write(conn, ts, data)
        for mcap in tmp.glob('*.mcap'):  # its chunks checked as they are read
            seal_mcap(mcap)
        tmp.rename(path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return path


def _sequence_records(writer: Writer, seq: Sequence, cloud_topic: str, gt_topic: str,
                      world_frame: str) -> Iterator[tuple]:
    conn = writer.add_connection(cloud_topic, CLOUD_TYPE, typestore=TYPESTORE)
    for stamp, cloud in zip(seq.stamps_ns, seq.clouds):
        msg = cloud_message(cloud, int(stamp), seq.frame_id, ROSBAGS_MSGS)
        yield conn, int(stamp), TYPESTORE.serialize_cdr(msg, CLOUD_TYPE)
    if seq.gt is not None:
        gconn = writer.add_connection(gt_topic, ODOMETRY_TYPE, typestore=TYPESTORE)
        for stamp, pose in zip(seq.gt.stamps_ns, seq.gt.poses):
            msg = odometry_message(pose, int(stamp), world_frame, seq.frame_id, ROSBAGS_MSGS)
            yield gconn, int(stamp), TYPESTORE.serialize_cdr(msg, ODOMETRY_TYPE)
    if seq.imu is not None:
        iconn = writer.add_connection(seq.imu.topic, IMU_TYPE, typestore=TYPESTORE)
        for i, stamp in enumerate(seq.imu.stamps_ns):
            msg = imu_message(seq.imu, i, ROSBAGS_MSGS)
            yield iconn, int(stamp), TYPESTORE.serialize_cdr(msg, IMU_TYPE)
    for raw in seq.carried:
        if raw.msgtype not in TYPESTORE.types:
            raise SequenceError(f'{raw.topic}: cannot write {raw.msgtype}: not a ROS 2 Jazzy '
                                f'message type rosbags knows')
        rconn = writer.add_connection(raw.topic, raw.msgtype, typestore=TYPESTORE)
        for stamp, payload in zip(raw.stamps_ns, raw.payloads):
            yield rconn, int(stamp), payload


def _carried_records(writer: Writer, source: Path, skip: set[str]) -> Iterator[tuple]:
    reader = _open(source)
    try:
        conns = [c for c in reader.connections if c.topic not in skip]
        if not conns:  # (rosbags reads every connection when given none)
            return
        out = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                           rihs01=c.digest, typestore=TYPESTORE)
               for c in conns}
        for conn, ts, raw in reader.messages(connections=conns):
            yield out[conn.id], ts, bytes(raw)
    finally:
        reader.close()
