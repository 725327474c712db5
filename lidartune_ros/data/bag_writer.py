"""Write sequences as rosbag2 (sqlite3, mcap), through rosbags; and the messages they hold."""

import shutil
import sqlite3
from collections.abc import Iterator
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Writer

from lidartune_ros.config.schema import BAG_VERSIONS, DEFAULT_BAG_VERSION
from lidartune_ros.data import pointcloud
from lidartune_ros.data.bag import STORAGES, open_bag
from lidartune_ros.data.carried import RawTopic
from lidartune_ros.data.conversions import position_quaternion, sec_nanosec
from lidartune_ros.data.imu import IMU_TYPE, Imu
from lidartune_ros.data.integrity import seal_mcap, sqlite_path_ok
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.typestore import CLOUD_TYPE, ODOMETRY_TYPE, TF_TOPICS, TF_TYPE, TYPESTORE
from lidartune_ros.errors import SequenceError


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
                   carry_from: Path | str | None = None, world_frame: str = 'map',
                   version: int = DEFAULT_BAG_VERSION) -> Path:
    """Write ``seq`` (its IMU and carried topics too) as a rosbag2 of metadata ``version``; the
    other topics of bag ``carry_from`` are copied over with the QoS they were recorded with.

    Writes into a temporary sibling directory and renames it, so a failure leaves nothing.
    """
    path = Path(path)
    if storage not in STORAGES:
        raise SequenceError(f'storage must be one of {", ".join(STORAGES)}, but got {storage!r}')
    if version not in BAG_VERSIONS:
        raise SequenceError(f'bag version must be one of {", ".join(map(str, BAG_VERSIONS))}, '
                            f'but got {version!r}')
    if path.exists():
        raise SequenceError(f'{path}: already exists; refusing to overwrite a bag')
    if storage == 'sqlite3':
        sqlite_path_ok(path)
    staging = path.with_name(f'.{path.name}.partial')
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    tmp = staging / path.name  # storage files are named after the bag directory
    try:
        with Writer(tmp, version=version, storage_plugin=STORAGES[storage]) as writer:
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
    except (OSError, sqlite3.Error) as err:  # e.g. a full disk: nothing is left behind
        raise SequenceError(f'{path}: could not write the bag: {err} (free some space or '
                            f'choose another folder)') from err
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
        rconn = writer.add_connection(raw.topic, raw.msgtype, typestore=TYPESTORE,
                                      offered_qos_profiles=_offered_qos(raw.topic))
        for stamp, payload in zip(raw.stamps_ns, raw.payloads):
            yield rconn, int(stamp), payload


def _carried_records(writer: Writer, source: Path, skip: set[str]) -> Iterator[tuple]:
    reader = open_bag(source)
    try:
        conns = [c for c in reader.connections if c.topic not in skip]
        if not conns:  # (rosbags reads every connection when given none)
            return
        out = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                           rihs01=c.digest, typestore=TYPESTORE,
                                           offered_qos_profiles=_recorded_qos(c))
               for c in conns}
        for conn, ts, raw in reader.messages(connections=conns):
            yield out[conn.id], ts, bytes(raw)
    finally:
        reader.close()


# /tf_static as tf2's static broadcaster offers it, so `ros2 bag play` hands it to late joiners
_STATIC_QOS = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
                  deadline=QosTime(0, 0), lifespan=QosTime(0, 0),  # 0: the RMW's default
                  liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=QosTime(0, 0),
                  avoid_ros_namespace_conventions=False)


def _offered_qos(topic: str) -> tuple[Qos, ...]:
    """The QoS a topic we write is offered with: transient local for /tf_static, else none."""
    return (_STATIC_QOS,) if TF_TOPICS.get(topic) else ()


def _recorded_qos(conn: Connection) -> tuple[Qos, ...]:
    """The QoS a topic of a source bag was recorded with (none from other formats)."""
    ext = conn.ext
    return tuple(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else ()
