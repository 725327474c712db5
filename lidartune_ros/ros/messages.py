"""Conversions between rclpy messages and this package's numpy types (the ROS edge)."""

import array
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import Imu as ImuMsg
from sensor_msgs.msg import PointCloud2, PointField

from lidartune_ros.data import pointcloud
from lidartune_ros.data.conversions import pose_matrix, position_quaternion, sec_nanosec

if TYPE_CHECKING:  # annotations only
    from lidartune_ros.data.imu import Imu
    from lidartune_ros.data.trajectory import Trajectory


def ns_to_stamp(stamp_ns: int) -> Time:
    sec, nanosec = sec_nanosec(stamp_ns)
    return Time(sec=sec, nanosec=nanosec)


def to_cloud_msg(points: np.ndarray, stamp_ns: int, frame_id: str) -> PointCloud2:
    """A PointCloud2 holding the structured ``points`` (one copy of the bytes)."""
    msg = PointCloud2()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.height, msg.width = 1, len(points)
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=c)
                  for n, o, d, c in pointcloud.point_fields(points.dtype)]
    msg.is_bigendian = pointcloud.is_bigendian(points.dtype)
    msg.point_step = points.dtype.itemsize
    msg.row_step = msg.point_step * len(points)
    msg.data = array.array('B', np.ascontiguousarray(points).tobytes())
    msg.is_dense = True
    return msg


def to_imu_msg(imu: 'Imu', index: int) -> ImuMsg:
    """Message ``index`` of ``imu``; orientation unknown (covariance[0] = -1, by the spec)."""
    msg = ImuMsg()
    msg.header.stamp = ns_to_stamp(int(imu.stamps_ns[index]))
    msg.header.frame_id = imu.frame_id
    msg.orientation.w = 1.0
    msg.orientation_covariance[0] = -1.0
    w, a = imu.angular_velocity[index], imu.linear_acceleration[index]
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, w)
    a_msg = msg.linear_acceleration
    a_msg.x, a_msg.y, a_msg.z = map(float, a)
    return msg


def imu_from_msg(msg: ImuMsg) -> tuple[np.ndarray, np.ndarray]:
    """(angular velocity, linear acceleration) of a sensor_msgs/Imu."""
    w, a = msg.angular_velocity, msg.linear_acceleration
    return np.array([w.x, w.y, w.z]), np.array([a.x, a.y, a.z])


def pose_from_odometry(msg: Odometry) -> np.ndarray:
    """4x4 pose of a nav_msgs/Odometry; all NaN for a NaN or zero quaternion (divergence)."""
    pose = pose_matrix(msg.pose.pose.position, msg.pose.pose.orientation)
    return np.full((4, 4), np.nan) if pose is None else pose


def to_odometry_msg(pose: np.ndarray, stamp: Time, frame_id: str, child_frame_id: str,
                    position_cov: float, orientation_cov: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    _set_pose(msg.pose.pose, pose)
    cov = np.zeros(36)
    cov[[0, 7, 14]] = position_cov
    cov[[21, 28, 35]] = orientation_cov
    msg.pose.covariance = cov.tolist()
    return msg


def to_transform_msg(pose: np.ndarray, stamp: Time, frame_id: str,
                     child_frame_id: str) -> TransformStamped:
    """``frame_id <- child_frame_id`` = the 4x4 ``pose``, as a geometry_msgs/TransformStamped."""
    msg = TransformStamped()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, frame_id, child_frame_id
    t, r = msg.transform.translation, msg.transform.rotation
    (t.x, t.y, t.z), (r.x, r.y, r.z, r.w) = position_quaternion(pose)
    return msg


def to_path_msg(traj: 'Trajectory', frame_id: str) -> Path:
    """``traj`` as a nav_msgs/Path from its first pose (so that a node's odometry and the
    ground truth, which start in different frames, overlay in rviz); NaN poses left out."""
    msg = Path()
    msg.header.frame_id = frame_id
    if len(traj.poses):
        msg.header.stamp = ns_to_stamp(int(traj.stamps_ns[-1]))
        start = np.linalg.inv(traj.poses[0])
    for stamp, pose in zip(traj.stamps_ns, traj.poses):
        if not np.isfinite(pose).all():
            continue
        stamped = PoseStamped()
        stamped.header.frame_id, stamped.header.stamp = frame_id, ns_to_stamp(int(stamp))
        _set_pose(stamped.pose, start @ pose)
        msg.poses.append(stamped)
    return msg


def _set_pose(msg, pose: np.ndarray) -> None:
    """A geometry_msgs/Pose ``msg`` set to the 4x4 ``pose``."""
    (msg.position.x, msg.position.y, msg.position.z), \
        (msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w) = \
        position_quaternion(pose)


def type_name(msg_class: type) -> str:
    """``sensor_msgs/msg/PointCloud2`` for the class ``sensor_msgs.msg.PointCloud2``."""
    return f'{msg_class.__module__.split(".")[0]}/msg/{msg_class.__name__}'
