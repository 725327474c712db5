"""The simulator: deterministic, real beam layouts, consistent worlds, a useful test bed."""

from dataclasses import replace

import numpy as np
import pytest
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP
from scipy.spatial import cKDTree

from lidartune_ros.data import pointcloud
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics import evaluate
from lidartune_ros.simulate import SCANNERS, SCENE_SPEED, scan, sensor_poses, simulate
from lidartune_ros.simulate.motion import car_path, kitti_path
from lidartune_ros.simulate.scenes import make_world

from conftest import ROOT

KITTI = ROOT.parent / 'shared' / 'data' / 'kitti_trajectories'


def test_same_seed_same_bag_other_seed_other_bag():
    a, b, c = (simulate('vlp16', 'forest', 3, seed=s) for s in (1, 1, 2))
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a.clouds, b.clouds))
    assert a.clouds[0].tobytes() != c.clouds[0].tobytes()


@pytest.mark.parametrize('sensor,beams,top,bottom', [('vlp16', 16, 15.0, -15.0),
                                                     ('hdl64', 64, 2.0, -24.33),
                                                     ('os1-128', 128, 22.5, -22.5)])
def test_beam_layout_and_sweep_time(sensor, beams, top, bottom):
    seq = simulate(sensor, 'urban', 1, seed=0)
    cloud = seq.clouds[0]
    assert SCANNERS[sensor].n_beams == beams
    xyz = pointcloud.xyz(cloud)
    elevation = np.degrees(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
    for ring, expected in ((0, top), (beams - 1, bottom)):
        sel = cloud['ring'] == ring
        assert sel.any(), f'no return on ring {ring}'
        assert abs(np.median(elevation[sel]) - expected) < 0.1
    assert cloud['t'].min() >= -0.1 - 1e-6 and cloud['t'].max() <= 0.0
    assert set(cloud.dtype.names) == {'x', 'y', 'z', 'intensity', 'ring', 't'}


def test_the_hdl64e_has_its_two_blocks_of_lasers():
    """The HDL-64E S2's upper block 1/3 deg apart, its lower block 1/2 deg apart."""
    cloud = simulate('hdl64', 'urban', 1, seed=0).clouds[0]
    xyz = pointcloud.xyz(cloud)
    elevation = np.degrees(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
    rings = np.array([np.median(elevation[cloud['ring'] == r]) for r in range(64)])
    np.testing.assert_allclose(-np.diff(rings[:32]), 1 / 3, atol=0.01)
    np.testing.assert_allclose(-np.diff(rings[32:]), 1 / 2, atol=0.01)
    assert rings[31] - rings[32] == pytest.approx(0.5, abs=0.01)


def _world_points(scanner, world, path, end_s, seed):
    """A noise-free sweep, each point moved to the world with the pose at its firing time."""
    cloud = scan(replace(scanner, range_noise=0.0, dropout=0.0), world, path, end_s,
                 np.random.default_rng(seed))
    poses = sensor_poses(path, world, end_s + cloud['t'].astype(float))
    return np.einsum('nij,nj->ni', poses[:, :3, :3], pointcloud.xyz(cloud)) + poses[:, :3, 3]


@pytest.mark.parametrize('scene', ['urban', 'forest', 'highway', 'corridor'])
def test_every_return_lies_on_the_static_world(scene):
    rng = np.random.default_rng(7)
    path = car_path(2.0, SCENE_SPEED[scene], rng)
    world = make_world(scene, path.xy, rng)
    first, later = (_world_points(SCANNERS['vlp16'], world, path, t, 1) for t in (0.2, 1.0))
    for points in (first, later):
        above = points[:, 2] - world.terrain.height(points[:, 0], points[:, 1])
        on_ground = np.abs(above) < 0.05  # ground solver tolerance, below the range noise
        assert on_ground.mean() > 0.05
        assert (above < -0.05).mean() < 0.001, 'returns below the terrain'
    # the same surfaces seen from two poses 0.8 s apart: near neighbours across sweeps
    dist, _ = cKDTree(first).query(later, distance_upper_bound=1.0)
    assert np.median(dist[np.isfinite(dist)]) < 0.35


def test_motion_during_the_sweep_distorts_the_cloud():
    """Without the per-point firing poses (no deskew) the sweep does not fit the world."""
    rng = np.random.default_rng(3)
    path = car_path(1.0, 15.0, rng, from_rest_s=0.0)  # at speed from the start
    world = make_world('urban', path.xy, rng)
    cloud = scan(replace(SCANNERS['vlp16'], range_noise=0.0, dropout=0.0), world, path, 0.5,
                 np.random.default_rng(0))
    xyz = pointcloud.xyz(cloud)
    end = sensor_poses(path, world, np.array([0.5]))[0]
    skewed = xyz @ end[:3, :3].T + end[:3, 3]
    firing = sensor_poses(path, world, 0.5 + cloud['t'].astype(float))
    exact = np.einsum('nij,nj->ni', firing[:, :3, :3], xyz) + firing[:, :3, 3]
    shift = np.linalg.norm(skewed - exact, axis=1)
    assert shift.max() == pytest.approx(15.0 * 0.1, rel=0.1)  # a full sweep of motion
    assert np.median(shift) > 0.5


@pytest.mark.slow
def test_kiss_icp_tracks_an_urban_hdl64_sequence_with_a_plausible_error():
    seq = simulate('hdl64', 'urban', 80, seed=3)
    config = KISSConfig()
    config.mapping.voxel_size = 1.0
    odometry, poses = KissICP(config), []
    for cloud in seq.clouds:
        odometry.register_frame(pointcloud.xyz(cloud), cloud['t'].astype(float))
        poses.append(odometry.last_pose.copy())
    est = Trajectory(seq.stamps_ns, np.array(poses))
    error = evaluate('kitti', seq.gt, est, lengths=[10, 20, 30, 40]).value
    assert 0.1 < error < 3.0


@pytest.mark.skipif(not (KITTI / '00.txt').is_file(), reason='no shared KITTI trajectories')
def test_kitti_trajectory_drives_the_sensor_along_real_motion():
    path = kitti_path(KITTI / '00.txt', 100, 20)
    assert path.x[0] == 0 and path.y[0] == 0 and path.yaw[0] == pytest.approx(0)
    speed = np.hypot(np.diff(path.x), np.diff(path.y)) / 0.1
    assert 3.0 < np.median(speed) < 20.0  # a car in town
    assert np.median(np.abs(np.arctan2(np.diff(path.y), np.diff(path.x)) - path.yaw[1:])) < 0.1
    seq = simulate('vlp16', 'urban', 5, trajectory=KITTI / '00.txt', start=100)
    np.testing.assert_allclose(seq.gt.positions[:, :2],
                               np.column_stack(path.at(seq.stamps_ns * 1e-9)[:2]), atol=1e-9)


def test_the_vehicle_tilts_with_the_terrain_under_its_wheels():
    """Uphill along x (10 %): the nose up (ROS pitch < 0); a side slope: the roll."""
    from lidartune_ros.simulate.motion import PlanarPath
    from lidartune_ros.simulate.vehicle import terrain_tilt
    from lidartune_ros.simulate.world import Terrain, World
    t = np.linspace(0.0, 1.0, 11)
    path = PlanarPath(t, 5.0 * t, np.zeros_like(t), np.zeros_like(t))
    empty = np.zeros(0)
    for slope_x, slope_y in ((0.1, 0.0), (0.0, 0.1)):
        world = World(Terrain(slope_x, slope_y), empty.astype(int), *[empty] * 9)
        poses = sensor_poses(path, world, t)
        forward, left = poses[:, :3, 0], poses[:, :3, 1]
        np.testing.assert_allclose(forward[:, 2], slope_x / np.hypot(1, slope_x), atol=1e-9)
        np.testing.assert_allclose(left[:, 2], slope_y / np.hypot(1, slope_y), atol=1e-9)
    bumpy = Terrain(waves=np.array([[0.05, 2 * np.pi / 1.2, 0.0, 0.0]]))  # 1.2 m bumps
    roll, pitch = terrain_tilt(bumpy, np.linspace(0, 5, 50), np.zeros(50), np.zeros(50))
    assert np.abs(roll).max() == 0 and np.abs(pitch).max() == 0  # the suspension takes them


@pytest.mark.skipif(not (KITTI / '00.txt').is_file(), reason='no shared KITTI trajectories')
def test_a_kitti_trajectory_gives_the_sensor_its_roll_and_pitch():
    from scipy.spatial.transform import Rotation
    path = kitti_path(KITTI / '00.txt', 100, 20)
    assert np.abs(path.pitch).max() > 1e-3  # KITTI 00 is not flat
    seq = simulate('vlp16', 'urban', 5, trajectory=KITTI / '00.txt', start=100)
    yaw, pitch, roll = Rotation.from_matrix(seq.gt.poses[:, :3, :3]).as_euler('ZYX').T
    roll_at, pitch_at = path.tilt_at(seq.stamps_ns * 1e-9)
    np.testing.assert_allclose(pitch, pitch_at, atol=1e-9)
    np.testing.assert_allclose(roll, roll_at, atol=1e-9)


def test_range_noise_and_losses_follow_range_incidence_and_surface():
    from lidartune_ros.simulate.raycast import Hits
    from lidartune_ros.simulate.scanner import measured_ranges
    scanner = SCANNERS['hdl64']
    n = 20_000

    def spread_and_loss(range_m, cos_inc=1.0, roughness=0.0, reflectivity=0.5):
        hits = Hits(np.full((n, 1), range_m), np.full((n, 1), reflectivity),
                    np.full((n, 1), roughness), np.full((n, 1), cos_inc))
        got = measured_ranges(scanner, np.full((n, 1), range_m), hits,
                              np.random.default_rng(0))
        return float(np.nanstd(got)), float(np.isnan(got).mean())
    near, far = spread_and_loss(5.0), spread_and_loss(100.0)
    assert near[0] == pytest.approx(scanner.range_noise * 1.1, rel=0.05)
    assert far[0] > 2 * near[0]
    assert spread_and_loss(115.0, reflectivity=0.02)[1] > near[1] + 0.05  # little light back
    assert spread_and_loss(20.0, cos_inc=0.1)[0] > 2 * spread_and_loss(20.0)[0]
    assert spread_and_loss(20.0, roughness=0.08)[0] == pytest.approx(0.08, rel=0.1)
    assert spread_and_loss(115.0, reflectivity=0.02)[1] > 3 * spread_and_loss(115.0)[1]
    assert near[1] == pytest.approx(scanner.dropout, abs=0.005)
    quiet = replace(scanner, range_noise=0.0, dropout=0.0)
    hits = Hits(np.full((3, 1), 50.0), np.full((3, 1), 0.01), np.full((3, 1), 0.2),
                np.full((3, 1), 0.05))
    np.testing.assert_array_equal(measured_ranges(quiet, np.full((3, 1), 50.0), hits,
                                                  np.random.default_rng(0)), 50.0)


@pytest.mark.skipif(not (KITTI / '00.txt').is_file(), reason='no shared KITTI trajectories')
def test_a_kitti_trajectory_gives_the_sensor_its_height_and_the_ground_follows():
    path = kitti_path(KITTI / '00.txt', 1000, 60)  # a stretch of 00 that climbs 0.9 m
    rise = np.interp(np.array([0.6, 5.8]), path.times_s, path.z)
    assert rise[1] - rise[0] > 0.5
    seq = simulate('vlp16', 'urban', 57, trajectory=KITTI / '00.txt', start=1000, seed=2)
    z = seq.gt.positions[:, 2] - seq.gt.positions[0, 2]
    want = np.interp(seq.stamps_ns * 1e-9, path.times_s, path.z) - np.interp(
        seq.stamps_ns[0] * 1e-9, path.times_s, path.z)
    np.testing.assert_allclose(z, want, atol=0.4)  # up to the terrain's own roughness
    for i in (0, len(seq) - 1):  # the ground stays under the wheels: the lowest ring's range
        ring = seq.clouds[i][seq.clouds[i]['ring'] == 15]
        below = -pointcloud.xyz(ring)[:, 2]
        assert 1.2 < np.median(below) < 2.3


@pytest.mark.parametrize('scene', ['urban', 'forest', 'highway', 'corridor'])
def test_nothing_stands_on_the_road_after_a_corner(scene):
    """An L-shaped drive: what is placed beside the first street must not block the second."""
    leg = np.linspace(0.0, 80.0, 161)
    path = np.vstack([np.column_stack([leg, np.zeros_like(leg)]),
                      np.column_stack([np.full_like(leg, 80.0), leg])[1:]])
    world = make_world(scene, path, np.random.default_rng(4))
    road = np.vstack([np.linspace(p, q, 5) for p, q in zip(path[:-1], path[1:])])
    for k in range(len(world)):  # each footprint's distance to the road, in its own frame
        d = road - (world.cx[k], world.cy[k])
        if world.kind[k] == 0:  # a circle
            gap = np.hypot(*d.T) - world.a[k]
        else:
            c, s = np.cos(world.yaw[k]), np.sin(world.yaw[k])
            local = np.abs(np.column_stack([d @ (c, s), d @ (-s, c)])) - (world.a[k], world.b[k])
            gap = np.hypot(*np.maximum(local, 0.0).T)
        assert gap.min() >= 1.4, (k, world.kind[k], world.cx[k], world.cy[k])
