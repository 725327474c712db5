"""The vehicle that carries the sensor: where it rests on the terrain, how it tilts, and
which beams its body hides."""

from dataclasses import replace

import numpy as np

from lidartune_ros.data.conversions import yaw_pitch_roll
from lidartune_ros.simulate.motion import PlanarPath
from lidartune_ros.simulate.world import Terrain, World

SENSOR_HEIGHT = 1.73
WHEELBASE, TRACK = 2.7, 1.6  # m: where the vehicle rests on the terrain
SUSPENSION_M = 8.0           # m: shorter bumps do not tilt the vehicle
# the body under the sensor: x from, to; half width; top [m, sensor frame]. KITTI's car hides
# its HDL-64E's beams below -21.5 deg ahead and below -19.5 deg behind (its real scans)
VEHICLE = ((-2.26, 2.03, 0.95, -0.8),)


def sensor_poses(path: PlanarPath, world: World, t: np.ndarray) -> np.ndarray:
    """LiDAR poses (world <- sensor) at times ``t``, riding on the terrain: tilted as the
    vehicle rests on it at its wheels, or as the path's own roll and pitch say, and lifted
    over the bumps its suspension does not take up."""
    x, y, yaw = path.at(t)
    tilt = path.tilt_at(t)
    roll, pitch = terrain_tilt(world.terrain, x, y, yaw) if tilt is None else tilt
    poses = np.tile(np.eye(4), (len(t), 1, 1))
    poses[:, :3, :3] = yaw_pitch_roll(yaw, pitch, roll)
    z = sprung(world.terrain).height(x, y) + SENSOR_HEIGHT + path.lift_at(t)
    poses[:, :3, 3] = np.column_stack([x, y, z])
    return poses


def sprung(terrain: Terrain) -> Terrain:
    """The terrain as the vehicle's body rides it: without the bumps shorter than
    ``SUSPENSION_M``, which its suspension takes up."""
    long = 2 * np.pi / np.hypot(terrain.waves[:, 1], terrain.waves[:, 2]) >= SUSPENSION_M
    return replace(terrain, waves=terrain.waves[long])


def terrain_tilt(terrain: Terrain, x: np.ndarray, y: np.ndarray,
                 yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(roll, pitch) of a vehicle heading ``yaw`` whose wheels rest on the terrain; its
    suspension takes up the bumps shorter than ``SUSPENSION_M``."""
    terrain = sprung(terrain)
    c, s = np.cos(yaw), np.sin(yaw)
    ahead = terrain.height(x + c * WHEELBASE / 2, y + s * WHEELBASE / 2) \
        - terrain.height(x - c * WHEELBASE / 2, y - s * WHEELBASE / 2)
    left = terrain.height(x - s * TRACK / 2, y + c * TRACK / 2) \
        - terrain.height(x + s * TRACK / 2, y - c * TRACK / 2)
    return np.arctan2(left, TRACK), -np.arctan2(ahead, WHEELBASE)  # ROS: nose up < 0


def on_the_vehicle(directions: np.ndarray) -> np.ndarray:
    """Which beams (sensor-frame unit vectors, ... x 3) meet the vehicle under the sensor:
    the boxes of ``VEHICLE`` (KITTI keeps no return of its own car)."""
    blocked = np.zeros(directions.shape[:-1], bool)
    down = -directions[..., 2]
    with np.errstate(divide='ignore', invalid='ignore'):
        for x_min, x_max, half_width, top in VEHICLE:
            at = np.where(down > 0, -top / down, np.inf)  # where the ray meets the box top
            x, y = at * directions[..., 0], at * directions[..., 1]
            blocked |= (x >= x_min) & (x <= x_max) & (np.abs(y) <= half_width)
    return blocked
