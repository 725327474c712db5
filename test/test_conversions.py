"""The rotations written out in ``data/conversions.py`` against scipy's ``Rotation``."""

from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from lidartune_ros.data.conversions import (
    mount_pose,
    pose_matrix,
    position_quaternion,
    quaternion,
    rotation_matrix,
    yaw_pitch_roll,
)

RNG = np.random.default_rng(0)
# random ones, and those where one diagonal term or the trace leads: half-turns about each
# axis and about a diagonal, the identity, a turn of almost pi
ROTATIONS = Rotation.concatenate([
    Rotation.random(200, random_state=0), Rotation.identity(),
    *(Rotation.from_rotvec(np.pi * np.asarray(axis) / np.linalg.norm(axis))
      for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -1, 1])),
    Rotation.from_rotvec([0.0, 0.0, np.pi - 1e-9])])


def _quat(xyzw) -> SimpleNamespace:
    return SimpleNamespace(**dict(zip('xyzw', xyzw)))


def test_a_quaternion_gives_scipys_matrix_whatever_its_norm_and_sign():
    for rot, scale in zip(ROTATIONS, RNG.choice([-3.0, -1.0, 0.5, 1.0, 7.0], len(ROTATIONS))):
        np.testing.assert_allclose(rotation_matrix(_quat(scale * rot.as_quat())),
                                   rot.as_matrix(), atol=1e-12)
    assert rotation_matrix(_quat([0, 0, 0, 0])) is None
    assert rotation_matrix(_quat([np.nan, 0, 0, 1])) is None


def test_a_matrix_gives_scipys_quaternion_with_w_not_negative():
    for rot in ROTATIONS:
        got = quaternion(rot.as_matrix())
        want = rot.as_quat(canonical=True)
        assert got[3] >= 0
        np.testing.assert_allclose(got if got @ want > 0 else -got, want, atol=1e-12)
        np.testing.assert_allclose(rotation_matrix(_quat(got)), rot.as_matrix(), atol=1e-12)


def test_a_pose_goes_to_message_fields_and_back():
    for rot in ROTATIONS[:20]:
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rot.as_matrix(), RNG.normal(size=3)
        (x, y, z), xyzw = position_quaternion(pose)
        np.testing.assert_allclose(pose_matrix(SimpleNamespace(x=x, y=y, z=z), _quat(xyzw)),
                                   pose, atol=1e-12)
    assert all(np.isnan(v) for v in sum(position_quaternion(np.full((4, 4), np.nan)), []))


def test_euler_angles_are_scipys():
    yaw, pitch, roll = RNG.uniform(-np.pi, np.pi, (3, 50))
    expected = Rotation.from_euler('ZYX', np.column_stack([yaw, pitch, roll])).as_matrix()
    np.testing.assert_allclose(yaw_pitch_roll(yaw, pitch, roll), expected, atol=1e-12)
    for xyz_rpy in ([0.1, -0.05, 0.08, 30.0, -20.0, 90.0], [1, 2, 3, 170.0, 89.0, -45.0]):
        pose = mount_pose(xyz_rpy)
        np.testing.assert_allclose(
            pose[:3, :3], Rotation.from_euler('xyz', xyz_rpy[3:], degrees=True).as_matrix(),
            atol=1e-12)
        np.testing.assert_allclose(pose[:3, 3], xyz_rpy[:3])
