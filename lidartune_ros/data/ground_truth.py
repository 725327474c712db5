"""Ground truth: where it comes from (a bag topic, /tf, or a TUM or KITTI file), from the
config, and the files read."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lidartune_ros.config.schema import TunerConfig
from lidartune_ros.data.conversions import yaw_pitch_roll
from lidartune_ros.data.trajectory import Trajectory, read_kitti, read_text, read_tum
from lidartune_ros.errors import SequenceError


@dataclass(frozen=True)
class GroundTruthSource:
    """Where ground truth comes from: a bag topic, /tf, or a file (``tum`` or ``kitti``).

    Ground truth of a body other than the LiDAR is moved onto it by ``lidar_to_body``
    (body <- lidar, 4x4), or by body <- lidar read from /tf_static (``lidar_to_body_tf``).
    """

    topic: str | None = None
    file: Path | None = None
    format: str = 'tum'
    times: Path | None = None  # KITTI times.txt
    tf: tuple[str, str] | None = None  # (parent, child) looked up in /tf and /tf_static
    lidar_to_body: np.ndarray | None = None
    lidar_to_body_tf: bool = False
    body_frame: str = ''  # lidar_to_body_tf: default the ground truth's child frame
    optional: bool = False  # a bag without the topic has no ground truth (drift)


def ground_truth_source(cfg: TunerConfig) -> GroundTruthSource:
    """Where the config's ground truth comes from, paths resolved, the mounting as 4x4."""
    gt = cfg.data.ground_truth
    mount = gt.lidar_to_body
    matrix = None
    if mount is not None and not mount.tf_static:
        matrix = np.eye(4)
        roll, pitch, yaw = (np.array([a]) for a in mount.rpy)  # URDF rpy [rad]
        matrix[:3, :3] = yaw_pitch_roll(yaw, pitch, roll)[0]
        matrix[:3, 3] = mount.xyz
    return GroundTruthSource(
        topic=None if gt.file or gt.tf else gt.topic,
        file=cfg.resolve(gt.file) if gt.file else None, format=gt.format,
        times=cfg.resolve(gt.times) if gt.times else None,
        tf=(gt.tf.parent, gt.tf.child) if gt.tf and not gt.file else None,
        lidar_to_body=matrix, lidar_to_body_tf=mount is not None and mount.tf_static,
        body_frame=mount.body_frame if mount is not None else '')


def read_gt_file(source: GroundTruthSource) -> Trajectory:
    """Read a TUM or KITTI ground-truth file."""
    if source.format == 'tum':
        return read_tum(source.file)
    if source.format == 'kitti':
        return read_kitti(source.file, source.times)
    raise SequenceError(f'ground_truth.format must be tum or kitti, but got {source.format!r}')


def read_trajectory_file(path: Path | str, times: Path | str | None = None) -> Trajectory:
    """A TUM file, or a KITTI one (12 numbers a line, stamped by ``times``)."""
    first = read_text(path).split('\n', 1)[0].split() if Path(path).is_file() else []
    return read_kitti(path, times) if len(first) == 12 else read_tum(path)
