"""Arm targets abducted to keep the hands outside the legs: the geometry against MuJoCo's own meshes, closed-form
cases of the required angle, smoothness, and hands by the thighs through the whole retargeter."""

import mujoco
import numpy as np
import pytest

from beat2g1.retarget.hands import LEG_LINKS, HandLegGeometry, HandLegSpec, abduct, abduction, support_points
from beat2g1.robot import fk, load_g1
from beat2g1.robot.collision import hull_model, link_meshes

from .test_retarget import ARMS_DOWN, human

SPEC = HandLegSpec()


@pytest.fixture(scope="module")
def robot():
    return load_g1()


@pytest.fixture(scope="module")
def geometry(robot):
    return HandLegGeometry.of(robot)


@pytest.fixture(scope="module")
def hanging_hand(robot):
    """The left hand link's orientation in the standing pose (arms hanging), pelvis frame."""
    q = robot.standing_qpos
    poses = fk(q[None, :3], q[None, 3:7], q[None, 7:], robot, sole_points=False)
    rotation = poses.rotations[0]
    return rotation[robot.body_index("pelvis")].T @ rotation[robot.body_index("left_wrist_yaw_link")]


def test_the_leg_box_is_the_legs_mesh_vertices_placed_by_mujoco(robot, geometry):
    model = hull_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qpos[2], data.qpos[3] = 1.0, 1.0
    mujoco.mj_kinematics(model, data)
    pelvis = model.body("pelvis").id
    for side, (sign, name) in enumerate(((1.0, "left"), (-1.0, "right"))):
        legs = {model.body(f"{name}_{link}").id for link in LEG_LINKS}
        points = []
        for geom in range(model.ngeom):
            if model.geom_bodyid[geom] in legs and model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
                mesh = model.geom_dataid[geom]
                first, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
                local = model.mesh_vert[first:first + count]
                points.append(local @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom])
        local = (np.concatenate(points) - data.xpos[pelvis]) @ data.xmat[pelvis].reshape(3, 3)
        local[:, 1] *= sign
        np.testing.assert_allclose(geometry.leg_box[side], np.stack([local.min(axis=0), local.max(axis=0)], axis=1),
                                   atol=1e-3)
    # The G1's hip motors reach 16.5 cm out from the pelvis' mid-plane, its shoulder pivots 10 cm less far.
    assert 0.15 < geometry.leg_box[0, 1, 1] < 0.18


def _hanging(hand, lateral, forward=0.0, height=-0.55, frames=1):
    """Targets of a left arm hanging straight down from a shoulder pivot at ``lateral``, the hand link oriented as
    ``hand`` (pelvis = world): shoulder, wrist, hand orientation, pelvis position and orientation."""
    shoulder = np.tile([forward, lateral, 0.3], (frames, 1))
    return (shoulder, shoulder + [0.0, 0.0, height], np.tile(hand, (frames, 1, 1)), np.zeros((frames, 3)),
            np.tile(np.eye(3), (frames, 1, 1)))


def test_a_hand_inside_the_legs_is_turned_out_to_the_gap(geometry, hanging_hand):
    shoulder, wrist, hand, pelvis, pelvis_rot = _hanging(hanging_hand, lateral=0.12)
    angle = abduction(shoulder, wrist, hand, pelvis, pelvis_rot, geometry, 0, SPEC)[0]
    assert angle > 0.05
    # Closed form: after the turn about x through the shoulder, the innermost hand vertex sits at l_out + gap
    # (the softplus adds at most softness_rad * log 2 of extra angle).
    turn = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(angle), -np.sin(angle)], [0.0, np.sin(angle), np.cos(angle)]])
    hand_points = (geometry.hand_points[0] @ hand[0].T + wrist[0] - shoulder[0]) @ turn.T + shoulder[0]
    inner = hand_points[:, 1].min()
    l_out = geometry.leg_box[0, 1, 1]
    assert l_out + SPEC.gap_m - 0.002 <= inner <= l_out + SPEC.gap_m + SPEC.softness_rad * np.log(2) * 0.6 + 0.01


def test_hands_in_front_of_above_or_far_outside_the_legs_keep_their_targets(geometry, hanging_hand):
    (x0, x1), _, (_, z_top) = geometry.leg_box[0]
    for case in (dict(lateral=0.12, forward=x1 + 0.25),                     # in front of the thighs
                 dict(lateral=0.12, forward=x0 - 0.25),                     # behind them
                 dict(lateral=0.12, height=-0.1),                           # above the hips
                 dict(lateral=0.35)):                                       # far outside
        shoulder, wrist, hand, pelvis, pelvis_rot = _hanging(hanging_hand, **case)
        angle = abduction(shoulder, wrist, hand, pelvis, pelvis_rot, geometry, 0, SPEC)[0]
        assert angle < 1e-3, case


def test_the_angle_is_smooth_as_a_hand_sweeps_past_the_thigh(geometry, hanging_hand):
    frames = 400
    forward = np.linspace(0.5, -0.4, frames)        # from in front of the thigh, past it, to behind it
    shoulder = np.column_stack([forward, np.full(frames, 0.12), np.full(frames, 0.3)])
    wrist = shoulder + [0.0, 0.0, -0.55]
    eye = np.tile(np.eye(3), (frames, 1, 1))
    angle = abduction(shoulder, wrist, np.tile(hanging_hand, (frames, 1, 1)), np.zeros((frames, 3)), eye, geometry, 0,
                      SPEC)
    assert angle.max() > 0.05 and angle[0] < 1e-3 and angle[-1] < 1e-3
    # The gates' smoothstep has slope 1.5 / band_m: the angle changes no faster than that times its largest value
    # per metre of hand travel (no jump), and its curvature 6 / band_m^2 bounds how fast the slope changes (no kink;
    # twice that for the innermost hand vertex changing as the hand moves).
    travel = np.abs(np.diff(forward)).max()
    step = np.abs(np.diff(angle))
    assert step.max() < 1.1 * 1.5 / SPEC.band_m * angle.max() * travel
    assert np.abs(np.diff(angle, 2)).max() < 2 * 6 / SPEC.band_m**2 * angle.max() * travel**2


def test_abduct_turns_the_arm_rigidly_about_the_shoulder_and_mirrors(geometry):
    frames = 3
    points, rotations = {"pelvis": np.zeros((frames, 3))}, {}
    for sign, name in ((1.0, "left"), (-1.0, "right")):
        points[f"{name}_shoulder"] = np.tile([0.0, sign * 0.12, 0.3], (frames, 1))
        points[f"{name}_elbow"] = points[f"{name}_shoulder"] + [0.0, 0.0, -0.2]
        points[f"{name}_wrist"] = points[f"{name}_shoulder"] + [0.0, 0.0, -0.45]
        for joint in ("shoulder", "elbow", "wrist"):
            rotations[f"{name}_{joint}"] = np.tile(np.eye(3), (frames, 1, 1))
    before = {k: v.copy() for k, v in points.items()}
    abduct(points, rotations, np.tile(np.eye(3), (frames, 1, 1)), geometry, SPEC)
    for name in ("left", "right"):
        for joint, length in (("elbow", 0.2), ("wrist", 0.45)):
            np.testing.assert_allclose(np.linalg.norm(points[f"{name}_{joint}"] - points[f"{name}_shoulder"], axis=1),
                                       length)
        np.testing.assert_allclose(points[f"{name}_shoulder"], before[f"{name}_shoulder"])
        # Link orientations turned by the same rotation as the wrist's offset from the shoulder.
        offset = points[f"{name}_wrist"][0] - points[f"{name}_shoulder"][0]
        np.testing.assert_allclose(rotations[f"{name}_wrist"][0] @ [0.0, 0.0, -0.45], offset, atol=1e-12)
    assert points["left_wrist"][0, 1] > before["left_wrist"][0, 1]       # outwards on both sides
    assert points["right_wrist"][0, 1] < before["right_wrist"][0, 1]
    np.testing.assert_allclose(points["left_wrist"][:, [0, 2]], points["right_wrist"][:, [0, 2]], atol=1e-4)


def test_arms_hanging_by_the_thighs_are_retargeted_without_touching_the_legs(retargeter):
    result = retargeter(human(ARMS_DOWN))
    spec = retargeter.config.clearance
    # The targets already hold the hands outside the hips: no protected pair came within its margin.
    assert result.report.min_clearance_m is None or result.report.min_clearance_m >= spec.margin_m - spec.tolerance_m


def test_support_points_keep_the_hulls_extremes_within_a_millimetre(robot):
    hand = robot.body_index("left_wrist_yaw_link")
    vertices = np.concatenate([m.hull_vertices for m in link_meshes(robot) if m.body == hand])
    support = support_points(vertices)
    assert len(support) < len(vertices) / 10
    directions = np.random.default_rng(0).normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    shortfall = (vertices @ directions.T).max(axis=0) - (support @ directions.T).max(axis=0)
    assert shortfall.min() >= 0.0 and shortfall.max() < 1e-3
