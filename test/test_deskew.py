"""A simulated sweep's geometry, its ``t`` field and its ground truth agree: motion
compensation with the true motion undoes the distortion, and it helps an odometry."""

import numpy as np
import pytest

import lidartune_ros.simulate as simulator
from lidartune_ros.data import pointcloud
from lidartune_ros.data.deskew import deskew
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics import evaluate
from lidartune_ros.metrics.drift import register
from lidartune_ros.simulate import SCANNERS, simulate


def deskewed(seq, i: int) -> np.ndarray:
    return deskew(seq.clouds[i], int(seq.stamps_ns[i]), seq.gt)


def test_a_deskewed_sweep_is_the_sweep_taken_standing_still(monkeypatch):
    """Deskewed by the truth, a sweep at 8 m/s registers onto the one the sensor fires
    standing at the sweep end to within the scan pattern's aliasing (2 cm), the raw sweep
    about half a sweep's motion (0.4 m) behind it."""
    moving = simulate('vlp16', 'urban', 8, seed=3)
    poses = simulator.sensor_poses

    def at_the_sweep_end(path, world, t):  # every firing of a sweep from its last pose
        t = np.asarray(t)
        return poses(path, world, np.full(len(t), t.max()) if len(t) > 100 else t)
    monkeypatch.setattr(simulator, 'sensor_poses', at_the_sweep_end)
    still = simulate('vlp16', 'urban', 8, seed=3)
    np.testing.assert_array_equal(moving.gt.poses, still.gt.poses)
    speed = np.linalg.norm(np.diff(moving.gt.positions[-2:], axis=0)) / 0.1
    for i in (5, 7):
        target = pointcloud.xyz(still.clouds[i]).astype(np.float64)
        raw = register(pointcloud.xyz(moving.clouds[i]).astype(np.float64), target, np.eye(4))
        fixed = register(deskewed(moving, i), target, np.eye(4))
        assert np.linalg.norm(fixed[:3, 3]) < 0.03
        assert np.linalg.norm(raw[:3, 3]) > 0.3 * speed * 0.1  # a good part of the smear


def kiss_rpe(seq, own_deskew: bool, truth: bool = False) -> float:
    from kiss_icp.kiss_icp import KissICP

    from lidartune_ros.pipelines.kiss_icp import TUNABLES, kiss_config
    values = {**{n: t.default for n, t in TUNABLES.items()}, 'data.deskew': own_deskew,
              'registration.max_num_threads': 1}
    odometry, poses = KissICP(kiss_config(values)), []
    for i, cloud in enumerate(seq.clouds):
        xyz = deskewed(seq, i) if truth else pointcloud.xyz(cloud).astype(np.float64)
        odometry.register_frame(xyz, cloud['t'].astype(np.float64))
        poses.append(odometry.last_pose.copy())
    return evaluate('rpe', seq.gt, Trajectory(seq.stamps_ns, np.array(poses))).value


@pytest.mark.slow
@pytest.mark.parametrize('seed', [11, 12])
def test_deskew_helps_kiss_icp_on_a_drive_from_rest(seed):
    """A car that starts standing (``simulate``'s paths do) and drives at 8 m/s: the clouds
    deskewed by the truth track better than the raw ones, and so do KISS-ICP's own deskewed
    ones (measured, seed 11: RPE 0.0239 and 0.0264 against 0.0304 m)."""
    seq = simulate('vlp16', 'urban', 80, seed=seed)
    assert np.linalg.norm(seq.gt.positions[1] - seq.gt.positions[0]) < 0.1  # from rest
    raw = kiss_rpe(seq, own_deskew=False)
    assert kiss_rpe(seq, own_deskew=False, truth=True) < raw
    assert kiss_rpe(seq, own_deskew=True) < raw


def test_without_per_point_times_a_cloud_is_not_moved(small_seq):
    cloud = small_seq.clouds[3][['x', 'y', 'z']]
    np.testing.assert_array_equal(deskew(cloud, int(small_seq.stamps_ns[3]), small_seq.gt),
                                  pointcloud.xyz(cloud).astype(np.float64))


def test_the_scanners_time_field_runs_from_the_sweep_start_to_its_end():
    """``t`` is the firing time relative to the stamp (the sweep end): -period .. 0, in
    firing order, the last column at 0."""
    seq = simulate('vlp16', 'urban', 2, seed=1)
    t = seq.clouds[1]['t'].astype(np.float64)
    assert t.max() == 0.0 and t.min() == pytest.approx(-SCANNERS['vlp16'].period_s, abs=1e-3)
    assert np.all(np.diff(t) >= 0)  # points in firing order
