"""Stamps and poses to and from message fields: rosbags and rclpy messages have the same
fields, so the bag reader and the ROS edge share these."""

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from lidartune_ros.errors import SequenceError

NS = 1_000_000_000


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time (``sec``, ``nanosec``) as integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def sec_nanosec(stamp_ns: int) -> tuple[int, int]:
    """Integer nanoseconds as the (sec, nanosec) of a builtin_interfaces/Time."""
    sec, nanosec = divmod(int(stamp_ns), NS)
    return sec, nanosec


def rotation_matrix(q: Any) -> np.ndarray | None:
    """3x3 rotation of a geometry_msgs/Quaternion; None for a non-finite or zero one."""
    quat = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
    if not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-9:
        return None
    return Rotation.from_quat(quat).as_matrix()


def pose_matrix(position: Any, orientation: Any) -> np.ndarray | None:
    """4x4 pose of a position (``x``, ``y``, ``z``) and a quaternion; None for a bad one."""
    rot = rotation_matrix(orientation)
    if rot is None:
        return None
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = position.x, position.y, position.z
    return out


def checked_pose(position: Any, orientation: Any, where: str) -> np.ndarray:
    """:func:`pose_matrix`, or a SequenceError naming ``where`` for a bad quaternion."""
    pose = pose_matrix(position, orientation)
    if pose is None:
        q = orientation
        raise SequenceError(f'{where}: invalid quaternion {[q.x, q.y, q.z, q.w]}')
    return pose


def position_quaternion(pose: np.ndarray) -> tuple[list[float], list[float]]:
    """(x, y, z) and (x, y, z, w) of a 4x4 pose, as Python floats for message fields;
    all NaN for a non-finite pose (a pipeline's failure, sent on as such)."""
    if not np.isfinite(pose).all():
        return [float('nan')] * 3, [float('nan')] * 4
    quat = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return [float(v) for v in pose[:3, 3]], [float(v) for v in quat]


def mount_pose(xyz_rpy: list[float]) -> np.ndarray:
    """4x4 pose of an offset [m] and roll, pitch, yaw [deg] (extrinsic x-y-z)."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler('xyz', xyz_rpy[3:], degrees=True).as_matrix()
    pose[:3, 3] = xyz_rpy[:3]
    return pose
