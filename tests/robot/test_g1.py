import mujoco
import numpy as np
import pytest

from beat2g1.robot import JOINT_NAMES, fk
from beat2g1.rotations import quat_wxyz_to_matrix

OFFICIAL_PREFIXES = (
    ["left_hip_pitch", "left_hip_roll", "left_hip_yaw", "left_knee", "left_ankle_pitch", "left_ankle_roll"]
    + ["right_hip_pitch", "right_hip_roll", "right_hip_yaw", "right_knee", "right_ankle_pitch", "right_ankle_roll"]
    + ["waist_yaw", "waist_roll", "waist_pitch"]
    + [f"left_{j}" for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                             "wrist_roll", "wrist_pitch", "wrist_yaw")]
    + [f"right_{j}" for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                              "wrist_roll", "wrist_pitch", "wrist_yaw")]
)


def test_joint_order_and_limits(robot):
    assert JOINT_NAMES == tuple(f"{n}_joint" for n in OFFICIAL_PREFIXES)
    assert robot.joint_names == JOINT_NAMES
    # A few limits from Unitree's model (g1_29dof_rev_1_0).
    assert robot.joint_lower[robot.joint_index("left_knee_joint")] == pytest.approx(-0.087267)
    assert robot.joint_upper[robot.joint_index("right_hip_roll_joint")] == pytest.approx(0.5236)
    assert robot.joint_lower[robot.joint_index("waist_roll_joint")] == pytest.approx(-0.52)
    assert np.all(robot.joint_lower < robot.joint_upper)


def test_body_tree(robot):
    assert robot.num_bodies == 30 and robot.body_names[0] == "pelvis"
    assert robot.body_parents[0] == -1 and robot.body_joints[0] == -1
    assert np.all(robot.body_parents[1:] < np.arange(1, 30))  # parents first
    parent = lambda name: robot.body_names[robot.body_parents[robot.body_index(name)]]  # noqa: E731
    assert parent("torso_link") == "waist_roll_link"
    assert parent("left_shoulder_pitch_link") == "torso_link"
    assert parent("right_ankle_roll_link") == "right_ankle_pitch_link"
    # Each hinge moves the body it is declared in.
    assert robot.body_names[np.flatnonzero(robot.body_joints == robot.joint_index("left_elbow_joint"))[0]] \
        == "left_elbow_link"


def test_sole_points_from_foot_capsules(robot):
    assert robot.sole_points.shape == (2, 14, 3)
    # mjlab's feet: capsule centre line at z = -0.025, radius 0.01 -> sole plane z = -0.035.
    np.testing.assert_allclose(robot.sole_points[..., 2], -0.035, atol=1e-12)
    np.testing.assert_allclose(robot.sole_points[..., 0].min(axis=1), -0.054, atol=1e-9)
    np.testing.assert_allclose(robot.sole_points[..., 0].max(axis=1), 0.132, atol=1e-9)
    # Half-widths as authored in the MJCF (its left foot1 capsule ends at y = -0.027).
    np.testing.assert_allclose(np.abs(robot.sole_points[..., 1]).max(axis=1), [0.027, 0.026], atol=1e-9)


def test_sole_points_touch_the_capsule_surfaces_in_any_pose(robot):
    """Independent check with MuJoCo's geom frames: every sole point lies on a foot capsule."""
    data = mujoco.MjData(robot.model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        quat = rng.normal(size=4)
        data.qpos[:] = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat),
                                       rng.uniform(robot.joint_lower, robot.joint_upper)])
        mujoco.mj_kinematics(robot.model, data)
        soles = fk(data.qpos[None, :3], data.qpos[None, 3:7], data.qpos[None, 7:], robot).sole_points[0]
        for foot, body in enumerate(robot.foot_bodies):
            geoms = [g for g in np.flatnonzero(robot.model.geom_bodyid == body + 1) if robot.model.geom_contype[g]]
            a = np.array([data.geom_xpos[g] + robot.model.geom_size[g, 1] * data.geom_xmat[g].reshape(3, 3)[:, 2]
                          for g in geoms])
            b = np.array([data.geom_xpos[g] - robot.model.geom_size[g, 1] * data.geom_xmat[g].reshape(3, 3)[:, 2]
                          for g in geoms])
            radius = robot.model.geom_size[geoms, 0]
            for point in soles[foot]:
                seg = b - a
                s = np.clip(np.einsum("ij,ij->i", point - a, seg) / np.einsum("ij,ij->i", seg, seg), 0, 1)
                distance = np.linalg.norm(point - (a + s[:, None] * seg), axis=1) - radius
                assert np.min(np.abs(distance)) < 1e-12


def test_standing_pose_soles_on_ground(robot):
    qpos = robot.standing_qpos
    assert qpos.shape == (36,) and np.array_equal(qpos[3:7], [1, 0, 0, 0])
    assert qpos[robot.joint_index("left_knee_joint") + 7] == pytest.approx(0.3)
    assert qpos[robot.joint_index("right_shoulder_roll_joint") + 7] == pytest.approx(-0.2)
    soles = fk(qpos[None, :3], qpos[None, 3:7], qpos[None, 7:], robot).sole_points
    assert soles[..., 2].min() == pytest.approx(0.0, abs=1e-12)
    # Close to mjlab's HOME keyframe root height (0.783675 m; it leaves a few mm of clearance).
    assert 0.775 < qpos[2] < 0.79
    # q = 0: the MJCF's pelvis height of 0.793 leaves the soles about 1 mm above the ground.
    zero = fk([[0, 0, 0.793]], [[1, 0, 0, 0]], np.zeros((1, 29)), robot).sole_points
    assert 0.0 < zero[..., 2].min() < 2e-3
    assert np.allclose(quat_wxyz_to_matrix(qpos[3:7]), np.eye(3))


def test_unknown_names_raise_with_suggestion(robot):
    with pytest.raises(ValueError, match="did you mean left_knee_joint"):
        robot.joint_index("left_knee")
    with pytest.raises(ValueError, match="unknown G1 body"):
        robot.body_index("head_link")
    with pytest.raises(ValueError, match="left_elbw_joint"):
        robot.joint_vector({"left_elbw_joint": 1.0})
    q = robot.joint_vector({"left_elbow_joint": 1.0})
    assert q[robot.joint_index("left_elbow_joint")] == 1.0 and np.count_nonzero(q) == 1
