"""KITTI odometry layout (velodyne/*.bin, times.txt, calib.txt, poses) -> Sequence."""

from pathlib import Path

import numpy as np

from lidartune_ros.errors import SequenceError
from lidartune_ros.sequence import Sequence
from lidartune_ros.trajectory import Trajectory, read_kitti

KITTI_DTYPE = np.dtype([('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('intensity', '<f4')])


def read_calib_tr(path: Path) -> np.ndarray:
    """The 4x4 ``Tr`` (velodyne -> camera 0) of a KITTI calib.txt."""
    for line in path.read_text().splitlines():
        if line.startswith('Tr:'):
            tr = np.eye(4)
            tr[:3, :] = np.array(line.split()[1:], dtype=float).reshape(3, 4)
            return tr
    raise SequenceError(f'{path}: no Tr line')


def camera_to_lidar(cam_poses: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """pose_velo = Tr^-1 * pose_cam * Tr."""
    return np.linalg.inv(tr) @ cam_poses @ tr


def read_kitti_sequence(seq_dir: Path, poses: Path | None = None) -> Sequence:
    """Read a KITTI odometry sequence; ground truth converted to the LiDAR frame."""
    scans = sorted((seq_dir / 'velodyne').glob('*.bin'))
    if not scans:
        raise SequenceError(f'{seq_dir}: no velodyne/*.bin scans')
    times_file = seq_dir / 'times.txt'
    if not times_file.is_file():
        raise SequenceError(f'{seq_dir}: no times.txt')
    stamps = np.round(np.loadtxt(times_file, ndmin=1) * 1e9).astype(np.int64)
    if len(stamps) != len(scans):
        raise SequenceError(f'{seq_dir}: {len(stamps)} times for {len(scans)} scans')
    clouds = tuple(np.fromfile(p, dtype=KITTI_DTYPE) for p in scans)
    gt = None
    poses = poses or (seq_dir / 'poses.txt' if (seq_dir / 'poses.txt').is_file() else None)
    if poses is not None:
        cam = read_kitti(poses).poses
        if len(cam) != len(scans):
            raise SequenceError(f'{poses}: {len(cam)} poses for {len(scans)} scans')
        gt = Trajectory(stamps, camera_to_lidar(cam, read_calib_tr(seq_dir / 'calib.txt')))
    return Sequence(seq_dir.name, stamps, clouds, 'velodyne', gt)
