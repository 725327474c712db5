"""Augmentation perturbs but never corrupts: world geometry, fields and time stay consistent."""

from dataclasses import replace

import numpy as np
import pytest

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.augment import (
    AugmentConfig,
    SmoothPerturbation,
    add_range_noise,
    augmented_copies,
    augmented_copy,
    random_transforms,
    reverse,
)
from lidartune_ros.errors import ConfigError

NO_NOISE = AugmentConfig(copies=4, range_noise=0.0)


def same_points(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal dtype and field values (padding bytes between fields carry no data)."""
    return a.dtype == b.dtype and all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


def _world(seq, i):
    pose = seq.gt.poses[i]
    return pointcloud.xyz(seq.clouds[i]) @ pose[:3, :3].T + pose[:3, 3]


def test_transform_keeps_world_geometry_exactly_without_noise(small_seq):
    copy = augmented_copy(small_seq, NO_NOISE, 0)
    assert not NO_NOISE.is_reversed(0)
    for i in range(len(small_seq)):
        before, after = pointcloud.xyz(small_seq.clouds[i]), pointcloud.xyz(copy.clouds[i])
        moved = np.linalg.norm(after - before, axis=1)
        assert moved.max() > 1e-4  # the cloud itself did move
        np.testing.assert_allclose(_world(copy, i), _world(small_seq, i), atol=2e-5)


def test_with_noise_world_points_differ_only_along_the_rays(small_seq):
    copy = augmented_copy(small_seq, AugmentConfig(), 1)
    diff = np.linalg.norm(_world(copy, 3) - _world(small_seq, 3), axis=1)
    assert 0.015 < np.std(diff) < 0.03 and diff.max() < 0.2


def test_range_noise_sigma_on_a_million_points():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-50, 50, (1_200_000, 3))
    noisy = add_range_noise(xyz.T, rng, 0.025).T
    residual = np.linalg.norm(noisy, axis=1) - np.linalg.norm(xyz, axis=1)
    assert abs(np.std(residual) / 0.025 - 1.0) < 0.05
    cross = np.cross(noisy, xyz) / np.linalg.norm(xyz, axis=1, keepdims=True)
    assert np.abs(cross).max() < 1e-6  # along the ray only


def test_random_transform_statistics():
    transforms = random_transforms(np.random.default_rng(1), 200_000, 0.05, 0.25)
    trans = np.linalg.norm(transforms[:, :3, 3], axis=1)
    angle = np.degrees(np.arccos(np.clip((np.trace(transforms[:, :3, :3], axis1=1, axis2=2)
                                          - 1) / 2, -1, 1)))
    # |N(0, s)| has mean s*sqrt(2/pi)
    assert trans.mean() == pytest.approx(0.05 * np.sqrt(2 / np.pi), rel=0.02)
    assert angle.mean() == pytest.approx(0.25 * np.sqrt(2 / np.pi), rel=0.02)


def test_reverse_twice_is_the_identity(small_seq):
    twice = reverse(reverse(small_seq))
    assert np.array_equal(twice.stamps_ns, small_seq.stamps_ns)
    for a, b in zip(twice.clouds, small_seq.clouds):
        for name in a.dtype.names:
            if name == 't':  # mirrored twice in float32: equal to rounding
                np.testing.assert_allclose(a[name], b[name], atol=1e-7)
            else:
                assert np.array_equal(a[name], b[name])
    # the deskew reference moves a sweep back and forth: interpolated inside, extrapolated
    # at the ends (constant velocity, so off by the path's curvature there)
    np.testing.assert_allclose(twice.gt.poses[1:-1], small_seq.gt.poses[1:-1], atol=2e-3)
    np.testing.assert_allclose(twice.gt.poses[[0, -1]], small_seq.gt.poses[[0, -1]], atol=0.05)


def test_reversed_motion_is_the_inverse_of_the_forward_motion(small_seq):
    back = reverse(small_seq)
    n = len(small_seq)
    assert np.all(np.diff(back.stamps_ns) > 0)
    fwd = np.linalg.inv(small_seq.gt.poses[:-1]) @ small_seq.gt.poses[1:]
    rev = np.linalg.inv(back.gt.poses[:-1]) @ back.gt.poses[1:]
    # reversed frame k holds original frame n-1-k, referenced a sweep earlier (its old start):
    # reversed step k undoes forward step n-3-k; the last one a step extrapolated before 0
    for k in range(0, n - 2):
        np.testing.assert_allclose(rev[k], np.linalg.inv(fwd[n - 3 - k]), atol=2e-3)
    t_fwd, t_back = small_seq.clouds[4]['t'], back.clouds[n - 5]['t']
    np.testing.assert_allclose(t_back, t_fwd.min() + t_fwd.max() - t_fwd, atol=1e-7)
    assert np.array_equal(back.clouds[n - 5]['ring'], small_seq.clouds[4]['ring'])


def test_fields_dtype_and_point_step_survive(small_seq):
    for copy in augmented_copies(small_seq, AugmentConfig()):
        for a in copy.clouds:
            assert a.dtype == small_seq.clouds[0].dtype
        assert copy.gt is not None and len(copy) == len(small_seq)
    copy = augmented_copy(small_seq, NO_NOISE, 0)
    assert np.array_equal(copy.clouds[2]['ring'], small_seq.clouds[2]['ring'])
    assert np.array_equal(copy.clouds[2]['intensity'], small_seq.clouds[2]['intensity'])


def test_deterministic_per_sequence_copy_and_seed(small_seq):
    cfg = AugmentConfig()
    for copy in (0, 2):
        a, b = augmented_copy(small_seq, cfg, copy), augmented_copy(small_seq, cfg, copy)
        c = augmented_copy(small_seq, replace(cfg, seed=1), copy)
        assert all(same_points(x, y) for x, y in zip(a.clouds, b.clouds))
        assert np.array_equal(a.gt.poses, b.gt.poses)
        assert not same_points(a.clouds[0], c.clouds[0])
    assert [s.name for s in augmented_copies(small_seq, cfg)] == [
        'small_aug0', 'small_aug1', 'small_aug2_rev', 'small_aug3_rev']


def test_extras_dropout_sectors_rings_range(small_seq):
    cfg = AugmentConfig(copies=1, range_noise=0, dropout=0.3, erase_sectors=2,
                        erase_sector_deg=45, keep_every_ring=2, max_range=30.0)
    out = augmented_copy(small_seq, cfg, 0)
    n_in, n_out = len(small_seq.clouds[0]), len(out.clouds[0])
    assert n_out < 0.5 * 0.7 * n_in * (270 / 360) * 1.1
    assert (out.clouds[0]['ring'] % 2 == 0).all()


def test_bad_knob_names_the_key():
    with pytest.raises(ConfigError, match='augmentation.reverse_fraction'):
        AugmentConfig(reverse_fraction=1.5)
    with pytest.raises(ConfigError, match='augmentation.model: must be one of paper, smooth'):
        AugmentConfig(model='jitter')
    with pytest.raises(ConfigError, match='augmentation.smooth_period_s'):
        AugmentConfig(model='smooth', smooth_period_s=0)
    with pytest.raises(ConfigError, match='augmentation.crop_lateral_m'):
        AugmentConfig(model='degenerate', crop_lateral_m=-1.0)


SMOOTH = AugmentConfig(copies=2, range_noise=0.0, model='smooth')


def test_smooth_moves_each_point_at_its_own_time_and_the_truth_at_the_stamp(small_seq):
    copy = augmented_copy(small_seq, SMOOTH, 0)
    delta = copy.clouds.transforms
    assert isinstance(delta, SmoothPerturbation)
    np.testing.assert_allclose(copy.gt.poses,
                               small_seq.gt.poses @ np.linalg.inv(delta.at(small_seq.stamps_ns)))
    for i in (0, len(small_seq) - 1):
        cloud, stamp = small_seq.clouds[i], int(small_seq.stamps_ns[i])
        times = point_time.absolute_times_ns(point_time.point_times(cloud, stamp)[0], stamp)
        at = delta.at(times)  # one transform per point, unbinned
        expected = np.einsum('nij,nj->ni', at[:, :3, :3], pointcloud.xyz(cloud)) + at[:, :3, 3]
        np.testing.assert_allclose(pointcloud.xyz(copy.clouds[i]), expected, atol=1e-3)
        # across the sweep the points are moved differently: not one rigid transform
        first, last = np.argmin(times), np.argmax(times)
        assert not np.allclose(at[first], at[last], atol=1e-6)


def test_smooth_is_band_limited_with_the_papers_magnitudes():
    """Knots a second apart: frame to frame it moves ~0.12x the per-frame jitter."""
    stamps = np.arange(2000) * 100_000_000  # 200 s at 10 Hz
    delta = SmoothPerturbation(np.random.default_rng(3), 0, int(stamps[-1]), 1.0, 0.05, 0.25)
    smooth = delta.at(stamps)[:, :3, 3]
    jitter = random_transforms(np.random.default_rng(3), len(stamps), 0.05, 0.25)[:, :3, 3]
    size = np.median(np.linalg.norm(smooth, axis=1))
    assert 0.5 * np.median(np.linalg.norm(jitter, axis=1)) < size < 1.5 * np.median(
        np.linalg.norm(jitter, axis=1))
    frame_to_frame = np.median(np.linalg.norm(np.diff(smooth, axis=0), axis=1))
    assert frame_to_frame < 0.2 * np.median(np.linalg.norm(np.diff(jitter, axis=0), axis=1))


def test_domain_copies_are_other_sensors_on_the_same_path(small_seq):
    cfg = AugmentConfig(copies=4, model='domain', range_noise=0.0, reverse_fraction=0)
    copies = augmented_copies(small_seq, cfg)
    counts = [len(c.clouds[0]) for c in copies]
    assert max(counts) < len(small_seq.clouds[0]) and len(set(counts)) == len(counts)
    for copy in copies:
        np.testing.assert_array_equal(copy.gt.poses, small_seq.gt.poses)  # no rigid move
        recorded = set(map(tuple, pointcloud.xyz(small_seq.clouds[2])))
        assert set(map(tuple, pointcloud.xyz(copy.clouds[2]))) <= recorded  # points removed


def test_degenerate_copies_crop_a_corridor_and_an_open_road(small_seq):
    """Even copies keep |x| <= 12-20 m (a corridor), odd ones |y| <= 6-10 m (an open road):
    exactly the recorded points inside the crop, the ground truth unmoved."""
    cfg = AugmentConfig(copies=4, model='degenerate', range_noise=0.0, reverse_fraction=0)
    recorded = pointcloud.xyz(small_seq.clouds[2])
    crops = []
    for i, copy in enumerate(augmented_copies(small_seq, cfg)):
        np.testing.assert_array_equal(copy.gt.poses, small_seq.gt.poses)  # no rigid move
        kept = pointcloud.xyz(copy.clouds[2])
        axis, (low, high) = (0, (12.0, 20.0)) if i % 2 == 0 else (1, (6.0, 10.0))
        crop = np.abs(kept[:, axis]).max()
        inside = recorded[np.abs(recorded[:, axis]) <= crop]
        assert np.abs(recorded[:, axis]).max() > high  # there is something to cut
        assert low - 0.5 < crop <= high
        assert sorted(map(tuple, kept)) == sorted(map(tuple, inside))
        crops.append(crop)
    assert len(set(crops)) == len(crops)  # drawn per copy


def _kiss_rpe(seq, deskew: bool) -> float:
    from kiss_icp.kiss_icp import KissICP

    from lidartune_ros.data.trajectory import Trajectory
    from lidartune_ros.metrics import evaluate
    from lidartune_ros.pipelines.kiss_icp import TUNABLES, kiss_config
    values = {**{n: t.default for n, t in TUNABLES.items()}, 'data.deskew': deskew}
    odometry = KissICP(kiss_config(values))
    poses = []
    for cloud in seq.clouds:
        odometry.register_frame(pointcloud.xyz(cloud), cloud['t'].astype(np.float64))
        poses.append(odometry.last_pose.copy())
    return evaluate('rpe', seq.gt, Trajectory(seq.stamps_ns, np.array(poses))).value


@pytest.mark.slow
def test_kiss_icp_deskews_smooth_copies_where_paper_copies_break_it():
    """With deskew, the paper's per-frame jumps break the constant-velocity model (measured
    here: RPE +16..37 %), the smooth perturbation does not (+4..10 %)."""
    from lidartune_ros.simulate import simulate
    seq = simulate('vlp16', 'urban', 60, seed=8, name='rpe')
    original = _kiss_rpe(seq, True)
    paper, smooth = ([_kiss_rpe(augmented_copy(seq, AugmentConfig(model=m), i), True)
                      for i in (0, 1)] for m in ('paper', 'smooth'))
    assert np.median(smooth) < 1.15 * original < np.median(paper)


@pytest.mark.slow
def test_kiss_icp_tracks_an_augmented_copy_about_as_well_as_the_original():
    """Augmentation perturbs, it does not corrupt: the RPE grows by less than a fifth of the
    per-frame translation noise (measured: 1.85 -> 2.12 cm on this sequence).

    Deskew off: a per-frame rigid jump breaks the constant-velocity model KISS-ICP deskews
    with (measured: +25..35 % RPE with deskew, +4..8 % without, on this sequence).
    """
    from lidartune_ros.simulate import simulate
    seq = simulate('vlp16', 'urban', 60, seed=8, name='rpe')
    original = _kiss_rpe(seq, False)
    cfg = AugmentConfig()
    copies = [_kiss_rpe(augmented_copy(seq, cfg, i), False) for i in (0, 1)]
    assert original <= np.median(copies) < original + 0.2 * cfg.trans_noise
