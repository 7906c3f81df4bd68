import numpy as np
import pytest

from beat2g1.motion import canonicalize, encode
from beat2g1.robot import fk
from beat2g1.rotations import heading, quat_wxyz_to_matrix
from tests.motion.test_frame39 import wandering_clip


def test_canonical_clip_starts_at_origin_facing_x_and_touches_ground(robot):
    root, quat, q = wandering_clip(robot, frames=300, yaw0=2.5)
    root = root + [0, 0, 0.37]  # floating
    motion, applied = canonicalize(root, quat, q, robot=robot)
    assert heading(quat_wxyz_to_matrix(motion.root_quat_wxyz[0])) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(motion.root_pos[0, :2], 0.0, atol=1e-12)
    soles = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot).sole_points
    assert soles[..., 2].min() == pytest.approx(0.0, abs=1e-12)
    assert applied.yaw == pytest.approx(heading(quat_wxyz_to_matrix(quat[0])))
    np.testing.assert_allclose(applied.origin, [root[0, 0], root[0, 1], 0.0])
    lowest = fk(root, quat, q, robot).sole_points[..., 2].min()
    assert applied.ground_offset == pytest.approx(-lowest)


def test_dynamics_preserved(robot):
    """Yaw increments, heading-frame velocities and joints are untouched; only rho changes."""
    root, quat, q = wandering_clip(robot, frames=120, yaw0=-2.0)
    motion, _ = canonicalize(root, quat, q, robot=robot)
    np.testing.assert_allclose(encode(motion.root_pos, motion.root_quat_wxyz, motion.q)[:, 6:],
                               encode(root, quat, q)[:, 6:], atol=1e-12)


def test_already_canonical_is_unchanged(robot):
    qpos = robot.standing_qpos
    motion, applied = canonicalize(qpos[None, :3], qpos[None, 3:7], qpos[None, 7:], robot=robot)
    np.testing.assert_allclose(motion.qpos[0], qpos, atol=1e-12)
    assert applied.yaw == 0.0 and applied.ground_offset == pytest.approx(0.0, abs=1e-12)
