"""Sensor paths (x, y, yaw over time, and roll and pitch where a recording or a gait gives
them): a car's or a walker's, generated, or from KITTI ground truth."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from lidartune_ros.data.kitti import camera_to_lidar
from lidartune_ros.data.trajectory import read_kitti

FROM_REST_S = 2.0  # s: generated paths start standing and reach their speed in this time

# KITTI odometry calibration Tr (velodyne -> left camera), sequence 00.
KITTI_TR = np.array([
    [4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -1.198459927713e-02],
    [-7.210626507497e-03, 8.081198471645e-03, -9.999413164504e-01, -5.403984729748e-02],
    [9.999738645903e-01, 4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01],
    [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class PlanarPath:
    """Vehicle position (m) and unwrapped yaw (rad) at ``times_s``; ``roll``, ``pitch``
    (rad) and ``z`` (m) when the path gives them, else empty (the vehicle then follows the
    terrain; with ``z`` the terrain follows the path)."""

    times_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    roll: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pitch: np.ndarray = field(default_factory=lambda: np.zeros(0))
    z: np.ndarray = field(default_factory=lambda: np.zeros(0))  # height, where recorded
    lift: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m above the rest height

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.interp(t, self.times_s, self.x), np.interp(t, self.times_s, self.y),
                np.interp(t, self.times_s, self.yaw))

    def tilt_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(roll, pitch) at ``t``, or None when the path has none."""
        if not len(self.roll):
            return None
        return np.interp(t, self.times_s, self.roll), np.interp(t, self.times_s, self.pitch)

    def lift_at(self, t: np.ndarray) -> np.ndarray | float:
        return np.interp(t, self.times_s, self.lift) if len(self.lift) else 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])


def car_path(duration_s: float, speed: float, rng: np.random.Generator,
             turn_rate: float = 0.12, dt: float = 0.01,
             from_rest_s: float = FROM_REST_S) -> PlanarPath:
    """A smooth car-like path: from rest up to speed over ``from_rest_s`` (a recording that
    starts with the vehicle standing, as most do: an odometry's first sweeps are then not
    distorted), then constant-ish speed; yaw rate a sum of random sinusoids."""
    t = np.arange(0.0, duration_s + 1.0, dt)
    freq = rng.uniform(0.02, 0.12, 3)
    phase = rng.uniform(0, 2 * np.pi, 3)
    amp = rng.uniform(0.3, 1.0, 3) * turn_rate / 3
    yaw_rate = (amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t + phase[:, None])).sum(0)
    yaw = np.cumsum(yaw_rate) * dt
    v = speed * (1.0 + 0.1 * np.sin(2 * np.pi * rng.uniform(0.02, 0.05) * t))
    if from_rest_s > 0:  # a half-cosine: the acceleration has no jump
        v *= 0.5 - 0.5 * np.cos(np.pi * np.minimum(t / from_rest_s, 1.0))
    x = np.cumsum(v * np.cos(yaw)) * dt
    y = np.cumsum(v * np.sin(yaw)) * dt
    return PlanarPath(t, x - x[0], y - y[0], yaw - yaw[0])


def handheld_path(duration_s: float, rng: np.random.Generator, speed: float = 1.4,
                  dt: float = 0.01) -> PlanarPath:
    """A sensor carried by a walker: a wandering heading, and a gait of ~1.8 steps/s that
    pitches (~30 deg/s), rolls (~15 deg/s), swings the heading (~20 deg/s) and bobs it
    (+-1.5 cm, ~2 m/s^2): the 6-DoF motion where an IMU carries information."""
    t = np.arange(0.0, duration_s + 1.0, dt)
    step_hz, phase = rng.uniform(1.6, 2.0), rng.uniform(0, 2 * np.pi, 4)
    heading = car_path(duration_s, speed, rng, turn_rate=0.5, dt=dt, from_rest_s=0.0)
    swing = 0.15 * np.sin(2 * np.pi * 0.4 * t + phase[0])
    pitch = 0.05 * np.sin(2 * np.pi * step_hz * t + phase[1])
    roll = 0.04 * np.sin(np.pi * step_hz * t + phase[2])
    lift = 0.015 * np.sin(2 * np.pi * step_hz * t + phase[3])
    return PlanarPath(t, heading.x, heading.y, heading.yaw + swing - swing[0], roll, pitch,
                      lift=lift)


def kitti_path(poses_file: Path | str, start: int, n_frames: int,
               period_s: float = 0.1) -> PlanarPath:
    """The LiDAR's motion along KITTI camera poses (frames ``start`` .. + n_frames): x, y and
    yaw, and its height, roll and pitch relative to the first pose."""
    cam = read_kitti(poses_file).poses
    if start < 0 or start >= len(cam) - 1:
        raise ValueError(f'--start {start} is outside the {len(cam)} poses of {poses_file}')
    cam = cam[start:start + n_frames + 1]
    velo = camera_to_lidar(cam, KITTI_TR)
    velo = np.linalg.inv(velo[0]) @ velo
    yaw, pitch, roll = Rotation.from_matrix(velo[:, :3, :3]).as_euler('ZYX').T
    times = np.arange(len(velo)) * period_s
    return PlanarPath(times, velo[:, 0, 3], velo[:, 1, 3], np.unwrap(yaw), roll, pitch,
                      velo[:, 2, 3])
