"""Stamps and poses to and from message fields: rosbags and rclpy messages have the same
fields, so the bag reader and the ROS edge share these.

The quaternion and Euler formulas are written out rather than taken from scipy's
``Rotation`` (whose results they match within 1e-12, ``test/test_conversions.py``): importing
``scipy.spatial`` costs 0.45 s of CPU, half a node's start-up, and a study starts nodes by
the hundred."""

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from lidartune_ros.errors import SequenceError

NS = 1_000_000_000
MOUNT_PARAMETER = 'imu_to_lidar'  # the IMU's pose in the LiDAR frame, as the LIO nodes take it
IDENTITY_MOUNT = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]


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
    x, y, z, w = quat / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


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
    return [float(v) for v in pose[:3, 3]], [float(v) for v in quaternion(pose[:3, :3])]


def quaternion(m: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of a 3x3 rotation ``m``, w >= 0, from its largest diagonal term
    (Shepperd)."""
    k = int(np.argmax([m[0, 0], m[1, 1], m[2, 2], np.trace(m)]))
    if k == 3:
        quat = [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 1 + np.trace(m)]
    else:
        i, j, n = k, (k + 1) % 3, (k + 2) % 3
        quat = [0.0] * 4
        quat[i] = 1 + m[i, i] - m[j, j] - m[n, n]
        quat[j] = m[j, i] + m[i, j]
        quat[n] = m[n, i] + m[i, n]
        quat[3] = m[n, j] - m[j, n]
    quat = np.array(quat) / np.linalg.norm(quat)
    return -quat if quat[3] < 0 else quat


def mount_pose(xyz_rpy: list[float]) -> np.ndarray:
    """4x4 pose of an offset [m] and roll, pitch, yaw [deg] (extrinsic x-y-z)."""
    pose = np.eye(4)
    roll, pitch, yaw = np.radians(xyz_rpy[3:])
    pose[:3, :3] = yaw_pitch_roll(np.array([yaw]), np.array([pitch]), np.array([roll]))[0]
    pose[:3, 3] = xyz_rpy[:3]
    return pose


def yaw_pitch_roll(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Rotation matrices Rz(yaw) Ry(pitch) Rx(roll), (N, 3, 3): what scipy's
    ``Rotation.from_euler('ZYX', ...)`` gives (within 1e-15), written out since a sweep needs
    one per firing column and scipy's takes 10x as long (2.7 against 0.25 ms for a VLP-16
    sweep's 1,800 columns, a tenth of the sweep)."""
    cy, sy, cp, sp, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (np.cos, np.sin))
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def mount_value(pose: np.ndarray) -> list[float]:
    """``pose`` as an ``imu_to_lidar`` value: x y z [m] qx qy qz qw."""
    position, xyzw = position_quaternion(pose)
    return [*position, *xyzw]


def parse_mount(value: Sequence[float]) -> np.ndarray | None:
    """The 4x4 pose of an ``imu_to_lidar`` value; None for a bad one."""
    value = list(value)
    if len(value) != 7 or abs(float(np.linalg.norm(value[3:])) - 1.0) > 1e-3:
        return None
    x, y, z, qx, qy, qz, qw = value
    return pose_matrix(SimpleNamespace(x=x, y=y, z=z), SimpleNamespace(x=qx, y=qy, z=qz, w=qw))
