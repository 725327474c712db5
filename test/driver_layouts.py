"""The PointCloud2 layouts of the common LiDAR drivers and Livox CustomMsg, and bags of
simulated sweeps in them.

Each layout is the driver's own (field names, types, offsets, point step, padding, organised
or not), read from its ROS 2 source:

- ``ouster``: ouster-ros ``ouster_ros::Point`` (``os_point.h``): x y z + pad, intensity f4,
  t u4 (ns since the scan's stamp), reflectivity, ring, ambient u2, range u4; 48 bytes
  (EIGEN_ALIGN16), organised: one row per beam, no-return cells NaN.
- ``velodyne``: velodyne_pointcloud ``PointcloudXYZIRT``: x y z intensity f4, ring u2,
  time f4 (s from the stamp: the last packet's by default, so negative); 22 bytes.
- ``hesai``: HesaiLidar_ROS_2.0 ``source_driver_ros2.hpp``: x y z intensity f4, ring u2,
  timestamp f8 (absolute s) at offset 18, packed: 26 bytes.
- ``robosense``: rslidar_sdk ``source_pointcloud_ros.hpp`` (XYZIRT): as Hesai's, organised
  (``send_by_rows``: a row per ring).
- ``livox``: livox_ros_driver2 ``LivoxPointXyzrtlt`` (``#pragma pack(1)``): x y z
  intensity f4, tag u1, line u1, timestamp f8 (absolute ns, as a double); 26 bytes.
"""

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Writer

from lidartune_ros.data.bag_writer import ROSBAGS_MSGS, imu_message, odometry_message
from lidartune_ros.data.imu import IMU_TYPE
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.typestore import CLOUD_TYPE, ODOMETRY_TYPE, TYPESTORE


@dataclass(frozen=True)
class DriverLayout:
    """One driver's point layout: numpy dtype with its offsets, and how it writes time."""

    fields: tuple[tuple[str, str, int], ...]  # name, numpy type, offset
    point_step: int
    time_field: str
    time_scale: float  # field units per second
    absolute: bool     # the field holds absolute times (else: from the scan's stamp)
    organised: bool    # one row per ring, no-return cells NaN

    @property
    def dtype(self) -> np.dtype:
        names, formats, offsets = zip(*self.fields)
        return np.dtype({'names': list(names), 'formats': list(formats),
                         'offsets': list(offsets), 'itemsize': self.point_step})


_XYZI = (('x', '<f4', 0), ('y', '<f4', 4), ('z', '<f4', 8), ('intensity', '<f4', 12))
_XYZIRT = (*_XYZI, ('ring', '<u2', 16), ('timestamp', '<f8', 18))
LAYOUTS = {
    'ouster': DriverLayout((('x', '<f4', 0), ('y', '<f4', 4), ('z', '<f4', 8),
                            ('intensity', '<f4', 16), ('t', '<u4', 20),
                            ('reflectivity', '<u2', 24), ('ring', '<u2', 26),
                            ('ambient', '<u2', 28), ('range', '<u4', 32)),
                           48, 't', 1e9, False, True),
    'velodyne': DriverLayout((*_XYZI, ('ring', '<u2', 16), ('time', '<f4', 18)),
                             22, 'time', 1.0, False, False),
    'hesai': DriverLayout(_XYZIRT, 26, 'timestamp', 1.0, True, False),
    'robosense': DriverLayout(_XYZIRT, 26, 'timestamp', 1.0, True, True),
    'livox': DriverLayout((*_XYZI, ('tag', 'u1', 16), ('line', 'u1', 17),
                           ('timestamp', '<f8', 18)), 26, 'timestamp', 1e9, True, False),
}
STAMP0_NS = 1_734_000_000 * 10**9  # a stamp of our time: absolute fields need one


def driver_scan(cloud: np.ndarray, stamp_ns: int, layout: DriverLayout
                ) -> tuple[np.ndarray, int]:
    """A simulated sweep (``t``: s from ``stamp_ns``, its end) as the driver writes it: its
    points (flat, or ``(rings, cols)`` organised) and the message's stamp (Ouster's: the
    sweep's first point, which its ``t`` counts from). Each point keeps its absolute time."""
    out = np.zeros(len(cloud), layout.dtype)
    for name in ('x', 'y', 'z', 'intensity'):
        out[name] = cloud[name]
    out['line' if 'line' in layout.dtype.names else 'ring'] = cloud['ring']
    offsets_ns = np.round(cloud['t'].astype(np.float64) * 1e9).astype(np.int64)
    if layout.dtype[layout.time_field].kind == 'u':  # counts from the sweep's start
        stamp_ns += int(offsets_ns.min())
        offsets_ns -= offsets_ns.min()
    if layout.absolute:  # a ns count in float64 has 256 ns steps today, as the drivers'
        times = (stamp_ns + offsets_ns) * (layout.time_scale * 1e-9)
    else:
        times = offsets_ns * (layout.time_scale * 1e-9)
    out[layout.time_field] = times
    if not layout.organised:
        return out, stamp_ns
    rings = cloud['ring']
    grid = np.zeros((int(rings.max()) + 1, int(np.bincount(rings).max())), layout.dtype)
    grid['x'] = grid['y'] = grid['z'] = np.nan
    for r in np.unique(rings):
        row = out[rings == r]
        grid[r, :len(row)] = row
    return grid, stamp_ns


def driver_message(points: np.ndarray, stamp_ns: int, frame_id: str = 'lidar'):
    """A rosbags PointCloud2 holding ``points`` as the driver lays them out (2-D: organised)."""
    msgs = ROSBAGS_MSGS
    dtype = points.dtype
    codes = {'f4': 7, 'f8': 8, 'u1': 2, 'u2': 4, 'u4': 6}
    fields = [msgs.PointField(name=n, offset=dtype.fields[n][1],
                              datatype=codes[dtype.fields[n][0].str[1:]], count=1)
              for n in dtype.names]
    height, width = points.shape if points.ndim == 2 else (1, len(points))
    header = msgs.Header(stamp=msgs.Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                         frame_id=frame_id)
    return msgs.PointCloud2(
        header=header, height=height, width=width, fields=fields, is_bigendian=False,
        point_step=dtype.itemsize, row_step=dtype.itemsize * width,
        data=np.frombuffer(np.ascontiguousarray(points).tobytes(), dtype=np.uint8),
        is_dense=points.ndim == 1)


def at_our_time(seq: Sequence) -> Sequence:
    """``seq`` stamped from ``STAMP0_NS`` on (its ground truth and IMU too)."""
    shift = STAMP0_NS - int(seq.stamps_ns[0]) + int(seq.stamps_ns[0]) % 10**8
    gt = None if seq.gt is None else replace(seq.gt, stamps_ns=seq.gt.stamps_ns + shift)
    imu = None if seq.imu is None else replace(seq.imu, stamps_ns=seq.imu.stamps_ns + shift)
    return replace(seq, stamps_ns=seq.stamps_ns + shift, gt=gt, imu=imu)


def write_driver_bag(path: Path, seq: Sequence, layout: DriverLayout) -> Path:
    """``seq`` as a rosbag2 whose /points are in ``layout``, with /ground_truth and /imu."""
    msgs = ROSBAGS_MSGS
    with Writer(path, version=8) as writer:
        conn = writer.add_connection('/points', CLOUD_TYPE, typestore=TYPESTORE)
        for stamp, cloud in zip(seq.stamps_ns, seq.clouds):
            points, msg_stamp = driver_scan(cloud, int(stamp), layout)
            writer.write(conn, msg_stamp, TYPESTORE.serialize_cdr(
                driver_message(points, msg_stamp), CLOUD_TYPE))
        gconn = writer.add_connection('/ground_truth', ODOMETRY_TYPE, typestore=TYPESTORE)
        for stamp, pose in zip(seq.gt.stamps_ns, seq.gt.poses):
            msg = odometry_message(pose, int(stamp), 'map', 'lidar', msgs)
            writer.write(gconn, int(stamp), TYPESTORE.serialize_cdr(msg, ODOMETRY_TYPE))
        if seq.imu is not None:
            _write_imu(writer, seq)
    return path


def _write_imu(writer: Writer, seq: Sequence) -> None:
    iconn = writer.add_connection(seq.imu.topic, IMU_TYPE, typestore=TYPESTORE)
    for i, stamp in enumerate(seq.imu.stamps_ns):
        writer.write(iconn, int(stamp), TYPESTORE.serialize_cdr(
            imu_message(seq.imu, i, ROSBAGS_MSGS), IMU_TYPE))


def _fired(cloud: np.ndarray, stamp_ns: int) -> np.ndarray:
    """Each point's absolute time [ns] (the simulator's ``t``: s from the stamp)."""
    return stamp_ns + np.round(cloud['t'].astype(np.float64) * 1e9).astype(np.int64)


def custom_message(cloud: np.ndarray, stamp_ns: int, package: str = 'livox_ros_driver2'):
    """A simulated sweep as a Livox CustomMsg: ``timebase`` (and the header's stamp) its
    first point's time, each point's ``offset_time`` from it [ns]."""
    types = TYPESTORE.types
    fired = _fired(cloud, stamp_ns)
    timebase = int(fired.min())
    point = types[f'{package}/msg/CustomPoint']
    points = [point(offset_time=int(f - timebase), x=float(p['x']), y=float(p['y']),
                    z=float(p['z']), reflectivity=int(min(max(p['intensity'], 0), 255)),
                    tag=0, line=int(p['ring']))
              for p, f in zip(cloud, fired)]
    msgs = ROSBAGS_MSGS
    header = msgs.Header(stamp=msgs.Time(sec=timebase // 10**9, nanosec=timebase % 10**9),
                         frame_id='livox_frame')
    return types[f'{package}/msg/CustomMsg'](
        header=header, timebase=timebase, point_num=len(points), lidar_id=0,
        rsvd=np.zeros(3, np.uint8), points=points)


def write_custom_bag(path: Path, seq: Sequence, package: str = 'livox_ros_driver2') -> Path:
    """``seq`` as a rosbag2 with its sweeps as Livox CustomMsg on /livox/lidar, and /imu."""
    msgtype = f'{package}/msg/CustomMsg'
    with Writer(path, version=8) as writer:
        conn = writer.add_connection('/livox/lidar', msgtype, typestore=TYPESTORE)
        for stamp, cloud in zip(seq.stamps_ns, seq.clouds):
            msg = custom_message(cloud, int(stamp), package)
            writer.write(conn, int(stamp), TYPESTORE.serialize_cdr(msg, msgtype))
        timebases = [_fired(c, int(s)).min() for c, s in zip(seq.clouds, seq.stamps_ns)]
        gt = seq.gt.interpolate(np.array(timebases))  # the truth at the scans' stamps
        gconn = writer.add_connection('/ground_truth', ODOMETRY_TYPE, typestore=TYPESTORE)
        for stamp, pose in zip(gt.stamps_ns, gt.poses):
            msg = odometry_message(pose, int(stamp), 'map', 'livox_frame', ROSBAGS_MSGS)
            writer.write(gconn, int(stamp), TYPESTORE.serialize_cdr(msg, ODOMETRY_TYPE))
        if seq.imu is not None:
            _write_imu(writer, seq)
    return path
