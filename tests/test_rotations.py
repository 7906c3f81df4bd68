import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.rotations import (
    heading,
    matrix_to_quat_wxyz,
    matrix_to_rot6d,
    quat_wxyz_to_matrix,
    rot6d_to_matrix,
    rotation_z,
    wrap_angle,
)


@pytest.fixture
def quats():
    q = np.random.default_rng(0).normal(size=(200, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quat_to_matrix_matches_scipy(quats):
    expected = Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_matrix()
    np.testing.assert_allclose(quat_wxyz_to_matrix(quats), expected, atol=1e-15)


def test_matrix_to_quat_round_trip_with_positive_w(quats):
    back = matrix_to_quat_wxyz(quat_wxyz_to_matrix(quats))
    assert np.all(back[:, 0] >= 0)
    np.testing.assert_allclose(back, quats * np.sign(quats[:, :1]), atol=1e-12)


def test_rot6d_is_first_two_columns_and_inverts(quats):
    matrices = quat_wxyz_to_matrix(quats)
    six = matrix_to_rot6d(matrices)
    np.testing.assert_array_equal(six[:, :3], matrices[:, :, 0])
    np.testing.assert_array_equal(six[:, 3:], matrices[:, :, 1])
    np.testing.assert_allclose(rot6d_to_matrix(six), matrices, atol=1e-15)
    np.testing.assert_array_equal(matrix_to_rot6d(np.eye(3)), [1, 0, 0, 0, 1, 0])


def test_rot6d_gram_schmidt_projects_noisy_input():
    noisy = np.array([2.0, 0.0, 0.0, 0.3, 1.0, 0.0])  # scaled x, y tilted towards x
    np.testing.assert_allclose(rot6d_to_matrix(noisy), np.eye(3), atol=1e-15)
    with pytest.raises(ValueError, match="degenerate"):
        rot6d_to_matrix(np.array([1.0, 0, 0, 2.0, 0, 0]))


def test_heading_and_rotation_z():
    angles = np.linspace(-3.1, 3.1, 13)
    np.testing.assert_allclose(heading(rotation_z(angles)), angles, atol=1e-15)
    # Heading ignores a pure pitch of the base.
    pitched = rotation_z(0.7) @ Rotation.from_euler("y", 0.4).as_matrix()
    assert heading(pitched) == pytest.approx(0.7)


def test_wrap_angle():
    np.testing.assert_allclose(wrap_angle(np.array([0.0, np.pi + 0.1, -np.pi - 0.1, 7.0])),
                               [0.0, -np.pi + 0.1, np.pi - 0.1, 7.0 - 2 * np.pi], atol=1e-15)
