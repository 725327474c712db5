"""Livox ``CustomMsg`` scans (livox_ros_driver2, and ROS 1's livox_ros_driver) as points.

The definitions are livox_ros_driver2's ``msg/CustomMsg.msg`` and ``msg/CustomPoint.msg``
(ROS 1's livox_ros_driver has the same), registered with rosbags so that bags without
message definitions (Humble's, ROS 1's read without them) decode too. A scan becomes the
driver's own PointCloud2 layout (``xfer_format: 0``): x y z intensity, tag, line, and
``timestamp``, each point's absolute time [ns] = ``timebase + offset_time``.
"""

from typing import Any

import numpy as np
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

CUSTOM_POINT = """\
uint32 offset_time
float32 x
float32 y
float32 z
uint8 reflectivity
uint8 tag
uint8 line
"""
CUSTOM_MSG = """\
std_msgs/Header header
uint64 timebase
uint32 point_num
uint8 lidar_id
uint8[3] rsvd
{package}/CustomPoint[] points
"""
PACKAGES = ('livox_ros_driver2', 'livox_ros_driver')
CUSTOM_TYPES = tuple(f'{package}/msg/CustomMsg' for package in PACKAGES)
POINT_DTYPE = np.dtype({'names': ['x', 'y', 'z', 'intensity', 'tag', 'line', 'timestamp'],
                        'formats': ['<f4', '<f4', '<f4', '<f4', 'u1', 'u1', '<f8'],
                        'offsets': [0, 4, 8, 12, 16, 17, 18], 'itemsize': 26})


def register(typestore: Typestore) -> None:
    """Make ``typestore`` know both packages' CustomMsg and CustomPoint."""
    types = {}
    for package in PACKAGES:
        types |= get_types_from_msg(CUSTOM_POINT, f'{package}/msg/CustomPoint')
        types |= get_types_from_msg(CUSTOM_MSG.format(package=package),
                                    f'{package}/msg/CustomMsg')
    typestore.register(types)


def custom_to_array(msg: Any) -> np.ndarray:
    """The points of a CustomMsg in the driver's PointCloud2 layout (:data:`POINT_DTYPE`)."""
    points = msg.points
    out = np.zeros(len(points), POINT_DTYPE)
    if not len(points):
        return out
    columns = np.array([(p.offset_time, p.x, p.y, p.z, p.reflectivity, p.tag, p.line)
                        for p in points], dtype=np.float64)
    for i, name in enumerate(('x', 'y', 'z', 'intensity', 'tag', 'line'), start=1):
        out[name] = columns[:, i]
    out['timestamp'] = float(msg.timebase) + columns[:, 0]
    finite = np.isfinite(out['x']) & np.isfinite(out['y']) & np.isfinite(out['z'])
    return out if finite.all() else out[finite]
