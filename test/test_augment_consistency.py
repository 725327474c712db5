"""Contract: an augmented copy's ground truth agrees with its clouds, for every augmentation
model, forward and reversed, each perturbation alone and all together.

The rigid perturbation is undone in the truth: mapped to the world by their own truths, a
copy's points land where the same copy's without it do. And KISS-ICP, in-process over the
copy (deskew off, voxel 1 m) and scored by RPE against the copy's own truth, tracks a reversed
copy as well as a forward one; a truth that disagrees with the clouds by a frame's
perturbation (a few cm) scores several times worse. (How much the perturbation itself costs
KISS-ICP is measured, not asserted: ``python benchmarks/reversal.py --copies``.)
"""

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from lidartune_ros.config import AUGMENT_MODELS, AugmentConfig
from lidartune_ros.data import pointcloud
from lidartune_ros.data.augment import augmented_copy, perturb, reverse
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.metrics import evaluate
from lidartune_ros.simulate import simulate

from conftest import sparse

TOLERANCE = 0.10  # within 10 %
SEEDS = (0, 1, 2)
PAPER = AugmentConfig(copies=2, reverse_fraction=0.5)  # copy 0 forward, copy 1 reversed
PERTURBATIONS = {  # each alone, then all together (the paper's defaults)
    'range': dict(trans_noise=0.0, rot_noise_deg=0.0),
    'translation': dict(range_noise=0.0, rot_noise_deg=0.0),
    'rotation': dict(range_noise=0.0, trans_noise=0.0),
    'all': {},
}


@cache
def drive():
    """50 VLP-16 sweeps, every 4th point (a wrong truth scores 3.5x worse, against 4.7x
    with every point; 1.6x faster)."""
    return sparse(simulate('vlp16', 'urban', 50, seed=11, name='consistency'), every=4)


@cache
def score(cfg: AugmentConfig, copy: int) -> float:
    return kiss_rpe(augmented_copy(drive(), cfg, copy))


def kiss_rpe(seq) -> float:
    from kiss_icp.kiss_icp import KissICP

    from lidartune_ros.pipelines.kiss_icp import TUNABLES, kiss_config
    values = {**{n: t.default for n, t in TUNABLES.items()}, 'data.deskew': False,
              'registration.max_num_threads': 1}
    odometry, poses = KissICP(kiss_config(values)), []
    for cloud in seq.clouds:
        odometry.register_frame(pointcloud.xyz(cloud), np.zeros(0))
        poses.append(odometry.last_pose.copy())
    return evaluate('rpe', seq.gt, Trajectory(seq.stamps_ns, np.array(poses))).value


def world_points(seq, i: int) -> np.ndarray:
    pose = seq.gt.poses[i]
    return pointcloud.xyz(seq.clouds[i]).astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]


RIGID = ('paper', 'smooth')  # the models that move clouds rigidly (the others ignore it)


@pytest.mark.parametrize('perturbation', PERTURBATIONS)
@pytest.mark.parametrize('copy', [0, 1], ids=['forward', 'reversed'])
@pytest.mark.parametrize('model', AUGMENT_MODELS)
def test_the_truth_puts_a_copys_points_where_the_unperturbed_copys_are(
        model, copy, perturbation):
    """Mapped to the world by its own truth, a scan of the copy lands on the same scan of
    the copy without the rigid perturbation: exactly for a per-frame transform, within the
    smooth perturbation's change over one sweep (under 1 cm) for ``smooth``."""
    cfg = replace(PAPER, model=model, **PERTURBATIONS[perturbation])
    moved = augmented_copy(drive(), cfg, copy)
    still = augmented_copy(drive(), replace(cfg, trans_noise=0.0, rot_noise_deg=0.0), copy)
    rigid = model in RIGID and perturbation != 'range'
    for i in (0, 17, len(moved) - 1):
        a, b = pointcloud.xyz(moved.clouds[i]), pointcloud.xyz(still.clouds[i])
        shift = np.median(np.linalg.norm(a - b, axis=1))
        assert shift > 1e-3 if rigid else shift == 0.0  # the clouds themselves moved, or not
        mismatch = np.linalg.norm(world_points(moved, i) - world_points(still, i), axis=1)
        assert np.median(mismatch) < (1e-2 if model == 'smooth' else 1e-4), (
            i, np.median(mismatch))


PLAIN = replace(PAPER, range_noise=0.0, trans_noise=0.0, rot_noise_deg=0.0)  # reversal alone
KISS_RUNS = pytest.mark.xdist_group('kiss_over_copies')  # in one process: its runs cached


@pytest.mark.slow
@KISS_RUNS
@pytest.mark.parametrize('perturbation', ['translation', 'all'])
@pytest.mark.parametrize('model', RIGID)
def test_kiss_icp_tracks_a_reversed_copy_as_well_as_the_forward_one(model, perturbation):
    """Reversal does not cost tracking quality with a rigid perturbation (a truth re-sampled
    across two frames' transforms made the reversed copy several times worse): the median
    RPE over three seeds of the reversed copies is within 10 % of the forward ones', plus
    what reversal alone moves (the spread of a copy without any perturbation)."""
    cfg = replace(PAPER, model=model, **PERTURBATIONS[perturbation])
    forward, backward = ([score(replace(cfg, seed=s), copy) for s in SEEDS] for copy in (0, 1))
    plain = [score(PLAIN, copy) for copy in (0, 1)]
    spread = max(plain[1] / plain[0] - 1.0, 0.0)
    assert np.median(backward) <= (1 + TOLERANCE + spread) * np.median(forward), (
        forward, backward, plain)


@pytest.mark.slow
@KISS_RUNS
def test_a_truth_resampled_after_the_perturbation_is_caught():
    """The check above can fail: reversing a perturbed copy (the order that mixed two
    frames' transforms in the reversed truth) scores several times worse."""
    wrong = reverse(perturb(drive(), PAPER, 1))
    still = augmented_copy(drive(), replace(PAPER, trans_noise=0.0, rot_noise_deg=0.0), 1)
    mismatch = np.linalg.norm(world_points(wrong, 17) - world_points(still, 17), axis=1)
    assert np.median(mismatch) > 0.01
    assert kiss_rpe(wrong) > 2 * score(PAPER, 1)  # the right copy's
