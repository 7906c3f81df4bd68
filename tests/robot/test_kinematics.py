"""Batched FK against two independent references: MuJoCo mj_kinematics and pinocchio."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import beat2g1.robot.kinematics as kinematics
from beat2g1.robot import fk
from tests.conftest import random_motion

TOLERANCE = 1e-9  # metres and radians


def rotation_angle_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) of a^T b, robust near zero: 2 asin(|a - b|_F / (2 sqrt 2))."""
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=(-2, -1)) / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


@pytest.fixture(scope="module")
def motion(robot):
    # Crosses several chunk boundaries (CHUNK_FRAMES = 4096) with a partial last chunk.
    return random_motion(robot, 2 * kinematics.CHUNK_FRAMES + 123, seed=7)


def test_matches_mujoco(robot, motion):
    poses = fk(*motion, robot)
    data = mujoco.MjData(robot.model)
    qpos = np.concatenate(motion, axis=1)
    frames = np.r_[0:200, kinematics.CHUNK_FRAMES - 5:kinematics.CHUNK_FRAMES + 5, len(qpos) - 50:len(qpos)]
    for t in frames:
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(robot.model, data)
        assert np.abs(poses.positions[t] - data.xpos[1:]).max() <= TOLERANCE
        assert rotation_angle_error(poses.rotations[t], data.xmat[1:].reshape(-1, 3, 3)).max() <= TOLERANCE
        for foot, body in enumerate(robot.foot_bodies):
            expected = data.xpos[body + 1] + robot.sole_points[foot] @ data.xmat[body + 1].reshape(3, 3).T
            assert np.abs(poses.sole_points[t, foot] - expected).max() <= TOLERANCE


def test_matches_pinocchio(robot, motion):
    model = pin.buildModelFromMJCF(str(robot.asset.mjcf_path))
    data = model.createData()
    assert [model.names[j] for j in range(2, model.njoints)] == list(robot.joint_names)
    frame_ids = [model.getFrameId(name, pin.FrameType.BODY) for name in robot.body_names]
    root_pos, quat, q = (m[:300] for m in motion)
    poses = fk(root_pos, quat, q, robot, sole_points=False)
    for t in range(300):
        # pinocchio's free-flyer quaternion is (x, y, z, w).
        pin.framesForwardKinematics(model, data, np.concatenate([root_pos[t], quat[t, [1, 2, 3, 0]], q[t]]))
        positions = np.array([data.oMf[f].translation for f in frame_ids])
        rotations = np.array([data.oMf[f].rotation for f in frame_ids])
        assert np.abs(poses.positions[t] - positions).max() <= TOLERANCE
        assert rotation_angle_error(poses.rotations[t], rotations).max() <= TOLERANCE


def test_chunking_does_not_change_results(robot, monkeypatch):
    motion = random_motion(robot, 50, seed=1)
    reference = fk(*motion, robot)
    monkeypatch.setattr(kinematics, "CHUNK_FRAMES", 7)
    chunked = fk(*motion, robot)
    # Equal up to the last bit of SIMD vs scalar-tail arithmetic.
    np.testing.assert_allclose(chunked.positions, reference.positions, rtol=0, atol=1e-15)
    np.testing.assert_allclose(chunked.rotations, reference.rotations, rtol=0, atol=1e-15)
    np.testing.assert_allclose(chunked.sole_points, reference.sole_points, rtol=0, atol=1e-15)


def test_out_reuses_storage(robot):
    first = fk(*random_motion(robot, 40, seed=2), robot)
    motion = random_motion(robot, 40, seed=3)
    again = fk(*motion, robot, out=first)
    assert again.positions.base is first.positions.base
    np.testing.assert_array_equal(again.rotations, fk(*motion, robot).rotations)
    with pytest.raises(ValueError, match="out: expected a BodyPoses from an earlier call with T = 39"):
        fk(*(m[:39] for m in motion), robot, out=first)
    with pytest.raises(ValueError, match="sole_points=False"):
        fk(*motion, robot, sole_points=False, out=first)


def test_poses_carry_asset_hash_and_names(robot):
    poses = fk(*random_motion(robot, 3), robot)
    assert poses.asset_sha256 == robot.asset.sha256
    assert poses.positions.shape == (3, 30, 3) and poses.rotations.shape == (3, 30, 3, 3)
    assert poses.sole_points.shape == (3, 2, 14, 3)
    np.testing.assert_array_equal(poses.position("torso_link"), poses.positions[:, robot.body_index("torso_link")])
    with pytest.raises(ValueError, match="unknown body"):
        poses.position("head")


def test_closed_form_zero_pose(robot):
    """q = 0, base at the origin: bodies sit at their MJCF offsets composed along the chain."""
    poses = fk([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0, 0.0]], np.zeros((1, 29)), robot)
    # Hip pitch is offset (0, +-0.064452, -0.1027) from the pelvis with no rotation.
    np.testing.assert_allclose(poses.position("left_hip_pitch_link")[0], [0, 0.064452, -0.1027], atol=1e-12)
    np.testing.assert_allclose(poses.position("right_hip_pitch_link")[0], [0, -0.064452, -0.1027], atol=1e-12)
    # Waist chain: waist_roll at (-0.0039635, 0, 0.044), torso at the same origin.
    np.testing.assert_allclose(poses.position("torso_link")[0], [-0.0039635, 0, 0.044], atol=1e-12)
    np.testing.assert_allclose(poses.rotations[0, robot.body_index("torso_link")], np.eye(3), atol=1e-12)


def test_single_hinge_rotation(robot):
    """Elbow at +90 degrees about its +y axis: the wrist swings from the forearm direction downwards."""
    q0, q1 = np.zeros((1, 29)), np.zeros((1, 29))
    q1[0, robot.joint_index("left_elbow_joint")] = np.pi / 2
    base = ([[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0, 0.0]])
    a, b = fk(*base, q0, robot), fk(*base, q1, robot)
    elbow = robot.body_index("left_elbow_link")
    R = a.rotations[0, elbow]
    expected = R @ np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float)  # R Ry(pi/2)
    np.testing.assert_allclose(b.rotations[0, elbow], expected, atol=1e-15)
    np.testing.assert_allclose(b.positions[0, elbow], a.positions[0, elbow], atol=1e-15)


@pytest.mark.parametrize(
    ("argument", "value", "message"),
    [
        ("root_pos", np.zeros((5, 2)), r"root_pos: expected shape \(T, 3\), got \(5, 2\)"),
        ("q", np.zeros((5, 28)), r"q: expected shape \(5, 29\), got \(5, 28\)"),
        ("q", np.zeros((4, 29)), r"q: expected shape \(5, 29\) \(same T as the other inputs\), got \(4, 29\)"),
        ("root_quat_wxyz", np.zeros((5, 3)), r"root_quat_wxyz: expected shape \(5, 4\)"),
        ("root_quat_wxyz", np.tile([2.0, 0, 0, 0], (5, 1)), r"root_quat_wxyz: expected unit quaternions"),
        ("q", np.full((5, 29), np.nan), r"q: 145 NaN/inf values in 5 frames \(first at frame 0\)"),
        ("root_pos", np.array([[0, 0, 0]] * 4 + [[0, np.inf, 0]]), r"root_pos: 1 NaN/inf values .* frame 4"),
        ("root_pos", "abc", r"root_pos: expected a numeric array"),
    ],
)
def test_bad_input(robot, argument, value, message):
    args = {"root_pos": np.zeros((5, 3)), "root_quat_wxyz": np.tile([1.0, 0, 0, 0], (5, 1)), "q": np.zeros((5, 29))}
    args[argument] = value
    with pytest.raises(ValueError, match=message):
        fk(robot=robot, **args)


def test_empty_input(robot):
    with pytest.raises(ValueError, match="at least one frame"):
        fk(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 29)), robot)
