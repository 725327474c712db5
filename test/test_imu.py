"""The IMU: simulated along the motion, mirrored for reversed copies, noised on request."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lidartune_ros.config import AugmentConfig
from lidartune_ros.data.augment import augmented_copy, reverse
from lidartune_ros.data.imu import Imu
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.errors import SequenceError
from lidartune_ros.simulate import simulate
from lidartune_ros.simulate.imu import GRAVITY

from conftest import cli


def _rotation_error_deg(seq: Sequence, first: int, last: int) -> tuple[float, float]:
    """The gyro integrated from scan ``first`` to ``last`` against the ground truth's
    rotation between them (deg), and that rotation's angle."""
    imu, gt = seq.imu, seq.gt
    rot = np.eye(3)
    between = (imu.stamps_ns > gt.stamps_ns[first]) & (imu.stamps_ns <= gt.stamps_ns[last])
    dt = 1.0 / imu.rate_hz
    for w in imu.angular_velocity[between]:
        rot = rot @ Rotation.from_rotvec(w * dt).as_matrix()
    truth = gt.poses[first, :3, :3].T @ gt.poses[last, :3, :3]
    return (np.degrees(Rotation.from_matrix(rot.T @ truth).magnitude()),
            np.degrees(Rotation.from_matrix(truth).magnitude()))


@pytest.fixture(scope='module')
def walk() -> Sequence:
    return simulate('vlp16', 'urban', 25, seed=3, motion='handheld', imu_rate=200,
                    imu_model='industrial-mems')


def test_a_walkers_imu_measures_its_motion(walk):
    assert walk.imu.rate_hz == pytest.approx(200.0)
    assert walk.imu.stamps_ns[0] > walk.stamps_ns[0] - 100_000_000  # in the first sweep
    assert walk.imu.stamps_ns[-1] == walk.stamps_ns[-1]
    peak = np.degrees(np.abs(walk.imu.angular_velocity).max(axis=0))
    assert (peak > 10).all() and (peak < 100).all(), peak  # tens of degrees per second
    error, turned = _rotation_error_deg(walk, 2, 22)
    assert turned > 5 and error < 0.3, (error, turned)
    force = walk.imu.linear_acceleration.mean(axis=0)  # gravity, up, in the sensor frame
    assert force[2] == pytest.approx(GRAVITY, abs=0.3) and np.hypot(*force[:2]) < 0.5


def test_a_reversed_copy_plays_the_imu_backwards_with_its_scans(walk):
    back = reverse(walk)
    error, turned = _rotation_error_deg(back, 2, 22)
    assert turned > 3 and error < 0.3, (error, turned)  # the reversed ground truth's turns
    assert np.all(np.diff(back.imu.stamps_ns) > 0)
    np.testing.assert_allclose(back.imu.angular_velocity, -walk.imu.angular_velocity[::-1])
    np.testing.assert_allclose(back.imu.linear_acceleration, walk.imu.linear_acceleration[::-1])


def test_mirroring_negates_a_turn_and_keeps_the_specific_force():
    stamps = np.arange(5) * 10_000_000
    imu = Imu(stamps, np.tile([0.0, 0.0, 0.5], (5, 1)), np.tile([1.0, 0.0, GRAVITY], (5, 1)))
    back = imu.mirrored(int(stamps[-1]))
    np.testing.assert_array_equal(back.stamps_ns, stamps)
    np.testing.assert_array_equal(back.angular_velocity[:, 2], -0.5)
    np.testing.assert_array_equal(back.linear_acceleration, imu.linear_acceleration)


def test_augmentation_leaves_the_imu_alone_unless_asked_to_add_noise(walk):
    plain = augmented_copy(walk, AugmentConfig(copies=2, reverse_fraction=0.0), 0)
    assert plain.imu is walk.imu  # the rigid jitter is the LiDAR's, an extrinsic jitter
    cfg = AugmentConfig(copies=2, reverse_fraction=0.0, imu_noise_scale=2.0)
    noisy = augmented_copy(walk, cfg, 0)
    extra = noisy.imu.angular_velocity - walk.imu.angular_velocity
    assert extra.std() == pytest.approx(2 * 1.7e-4 * np.sqrt(200), rel=0.1)  # 2 x density
    np.testing.assert_array_equal(augmented_copy(walk, cfg, 0).imu.angular_velocity,
                                  noisy.imu.angular_velocity)  # the same in every trial


def test_an_imu_stream_refuses_stamps_that_go_back():
    with pytest.raises(SequenceError, match='not increasing at message 2'):
        Imu(np.array([0, 5, 5]), np.zeros((3, 3)), np.zeros((3, 3)))


def test_simulate_writes_imu_and_its_mount(tmp_path):
    from lidartune_ros.data.bag import read_sequence
    result = cli('simulate', str(tmp_path / 'walk'), '--frames', '3', '--motion', 'handheld',
                 '--imu-rate', '100')
    assert result.returncode == 0, result.stderr
    seq = read_sequence(tmp_path / 'walk', carry='all')
    assert seq.imu.rate_hz == pytest.approx(100.0) and len(seq.imu) == 28
    assert [t.topic for t in seq.carried] == ['/ground_truth', '/tf_static']
    bad = cli('simulate', str(tmp_path / 'x'), '--imu-rate', '5')
    assert bad.returncode == 2 and 'imu rate must be 0 (none) or 10..2000 Hz' in bad.stderr


def test_augment_writes_a_reversed_copy_with_its_imu_backwards(tmp_path, walk):
    from lidartune_ros.data.bag import read_sequence
    from lidartune_ros.data.bag_writer import write_sequence
    bag = write_sequence(tmp_path / 'walk', walk)
    result = cli('augment', str(bag), str(tmp_path / 'aug'), '--copies', '2')
    assert result.returncode == 0, result.stderr
    forward = read_sequence(tmp_path / 'aug' / 'walk_aug0', carry='all')
    back = read_sequence(tmp_path / 'aug' / 'walk_aug1_rev', carry='all')
    np.testing.assert_allclose(forward.imu.angular_velocity, walk.imu.angular_velocity)
    np.testing.assert_allclose(back.imu.angular_velocity, -walk.imu.angular_velocity[::-1])
    assert [t.topic for t in back.carried] == ['/ground_truth', '/tf_static']
