"""Motion compensation with a known trajectory (the ground truth): each point moved from its
firing time to the scan's stamp. What an odometry's deskew approximates, done exactly."""

import numpy as np

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.trajectory import Trajectory


def deskew(cloud: np.ndarray, stamp_ns: int, trajectory: Trajectory) -> np.ndarray:
    """N x 3 points of ``cloud`` in the sensor frame at ``stamp_ns``: each moved from its
    absolute time (its per-point time field) by ``trajectory``'s poses, interpolated; a cloud
    without usable times comes back as it is."""
    xyz = pointcloud.xyz(cloud).astype(np.float64)
    times, _ = point_time.point_times(cloud, stamp_ns)
    if not len(times):
        return xyz
    stamps, index = np.unique(point_time.absolute_times_ns(times, stamp_ns),
                              return_inverse=True)
    end = trajectory.interpolate(np.array([stamp_ns])).poses[0]
    moves = (np.linalg.inv(end) @ trajectory.interpolate(stamps).poses)[index]
    return np.einsum('nij,nj->ni', moves[:, :3, :3], xyz) + moves[:, :3, 3]
