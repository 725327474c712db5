"""Synthetic LiDAR sequences: scanner model x procedural world x vehicle path."""

from pathlib import Path

import numpy as np

from lidartune_ros.data.bag_writer import static_transform
from lidartune_ros.data.clouds import LazyClouds
from lidartune_ros.data.imu import IMU_MODELS
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.simulate.imu import simulate_imu
from lidartune_ros.simulate.motion import (
    FROM_REST_S,
    PlanarPath,
    car_path,
    handheld_path,
    kitti_path,
)
from lidartune_ros.simulate.raycast import cast
from lidartune_ros.simulate.scanner import SCANNERS, Scanner, beam_directions, measured_ranges
from lidartune_ros.simulate.scenes import SCENES, make_world
from lidartune_ros.simulate.vehicle import on_the_vehicle, sensor_poses
from lidartune_ros.simulate.world import World

__all__ = ['FROM_REST_S', 'SCANNERS', 'SCENES', 'Scanner', 'scan', 'sensor_poses', 'simulate']

SCENE_SPEED = {'urban': 8.0, 'forest': 4.0, 'highway': 25.0, 'corridor': 1.5}
MOTIONS = ('car', 'handheld')
IMU_FRAME = 'imu'  # the frame of data.imu.Imu's default
IMU_LEAD_NS = 25_000_000  # past the differences' reach (simulate.imu.ACCEL_STEP_S)
POINT_DTYPE = np.dtype({'names': ['x', 'y', 'z', 'intensity', 't', 'ring'],
                        'formats': ['<f4', '<f4', '<f4', '<f4', '<f4', '<u2'],
                        'offsets': [0, 4, 8, 12, 16, 20], 'itemsize': 24})


def scan(scanner: Scanner, world: World, path: PlanarPath, end_s: float,
         rng: np.random.Generator) -> np.ndarray:
    """One sweep ending at ``end_s``; points in the sensor frame at each firing time.

    The ``t`` field is the firing time relative to the sweep end (seconds, <= 0).
    """
    n_cols = scanner.n_columns
    rel_t = (np.arange(1, n_cols + 1) / n_cols - 1.0) * scanner.period_s
    poses = sensor_poses(path, world, end_s + rel_t)
    local, local_az = beam_directions(scanner), scanner.azimuths()
    rot = poses[:, :3, :3]
    beams = local @ rot.transpose(0, 2, 1)  # each beam in the world
    column = rot[:, :, 0] * np.cos(local_az)[:, None] + rot[:, :, 1] * np.sin(local_az)[:, None]
    world_az = np.arctan2(column[:, 1], column[:, 0])
    tan_el = beams[..., 2] / np.hypot(beams[..., 0], beams[..., 1])
    centre = poses[n_cols // 2, :2, 3]
    near = world.near(centre[0], centre[1], scanner.max_range + 5.0)
    hits = cast(near, poses[:, :3, 3], world_az, tan_el, scanner.max_range,
                np.arctan2(beams[..., 1], beams[..., 0]))
    r = measured_ranges(scanner, hits.distance * np.sqrt(1.0 + tan_el ** 2), hits, rng)
    r[on_the_vehicle(local)] = np.nan
    col, ring = np.nonzero(np.isfinite(r))
    xyz = r[col, ring, None] * local[col, ring]
    points = np.zeros(len(col), POINT_DTYPE)
    points['x'], points['y'], points['z'] = xyz.T
    points['intensity'] = np.clip(hits.intensity[col, ring] + rng.normal(0, 0.03, len(col)),
                                  0, 1)
    points['t'] = rel_t[col]
    points['ring'] = ring
    return points


class SimulatedClouds(LazyClouds):
    """A drive's sweeps, ray-cast when read: sweep ``i`` is the same whenever it is read
    (its generator is seeded by the drive's seed and ``i``)."""

    def __init__(self, scanner: Scanner, world: World, path: PlanarPath, ends: np.ndarray,
                 seed: int) -> None:
        super().__init__(ends)
        self.scanner, self.world, self.path, self.seed = scanner, world, path, seed

    def make(self, index: int) -> np.ndarray:
        return scan(self.scanner, self.world, self.path, float(self.base[index]),
                    np.random.default_rng([self.seed, index]))


def simulate(sensor: str, scene: str, frames: int, *, trajectory: Path | str | None = None,
             start: int = 0, seed: int = 0, name: str | None = None,
             lazy: bool = False, motion: str = 'car', from_rest_s: float = FROM_REST_S,
             imu_rate: float = 0.0,
             imu_model: str = 'consumer-mems',
             imu_mount: np.ndarray | None = None) -> Sequence:
    """Simulate ``frames`` sweeps at 10 Hz; deterministic for a seed. ``lazy``: each sweep
    is ray-cast when it is read (``lidartune simulate`` writes scan by scan), else now.
    ``motion``: a car's (standing at first, at its speed after ``from_rest_s``; 0: at
    speed from the first sweep), or a walker's (``handheld``); ``imu_rate`` > 0 adds an IMU of
    ``imu_model`` at ``imu_mount`` (its pose in the LiDAR frame; None: the LiDAR's origin and
    axes), frame ``imu``, its mount on /tf_static, from just after the first sweep's start
    (``IMU_LEAD_NS``: the path starts there) to the last scan."""
    if sensor not in SCANNERS:
        raise ValueError(f'sensor must be one of {", ".join(SCANNERS)}, but got {sensor!r}')
    if scene not in SCENES:
        raise ValueError(f'scene must be one of {", ".join(SCENES)}, but got {scene!r}')
    if frames < 1:
        raise ValueError(f'frames must be >= 1, but got {frames=}.')
    if motion not in MOTIONS:
        raise ValueError(f'motion must be one of {", ".join(MOTIONS)}, but got {motion!r}')
    if not 0 <= from_rest_s < 1e6:
        raise ValueError(f'from-rest-s must be a number of seconds >= 0, but got {from_rest_s}')
    if imu_model not in IMU_MODELS:
        raise ValueError(f'imu model must be one of {", ".join(IMU_MODELS)}, '
                         f'but got {imu_model!r}')
    if not (imu_rate == 0 or 10.0 <= imu_rate <= 2000.0):
        raise ValueError(f'imu rate must be 0 (none) or 10..2000 Hz, but got {imu_rate:g}')
    scanner = SCANNERS[sensor]
    rng = np.random.default_rng(seed)
    duration = (frames + 1) * scanner.period_s
    if trajectory:
        path = kitti_path(trajectory, start, frames + 1, scanner.period_s)
    elif motion == 'handheld':
        path = handheld_path(duration, rng)
    else:
        path = car_path(duration, SCENE_SPEED[scene], rng, from_rest_s=from_rest_s)
    world = make_world(scene, path.xy, rng, path.z if len(path.z) else None)
    ends = (np.arange(frames) + 1) * scanner.period_s
    clouds = SimulatedClouds(scanner, world, path, ends, seed)
    stamps = np.round(ends * 1e9).astype(np.int64)
    gt = Trajectory(stamps, sensor_poses(path, world, ends))
    imu, carried = None, ()
    if imu_rate:
        mount = np.eye(4) if imu_mount is None else np.asarray(imu_mount, dtype=np.float64)
        imu = simulate_imu(lambda t: sensor_poses(path, world, t),
                           stamps[0] - round(scanner.period_s * 1e9) + IMU_LEAD_NS, stamps[-1],
                           imu_rate,
                           IMU_MODELS[imu_model], np.random.default_rng([seed, 0x494D55, 1]),
                           imu_to_lidar=mount)
        carried = (static_transform('lidar', IMU_FRAME, mount, int(stamps[0])),)
    return Sequence(name or f'{sensor}_{scene}_{seed}', stamps,
                    clouds if lazy else tuple(clouds), 'lidar', gt, imu, carried)
