"""The 39-D frame against eq. (2): closed-form trajectories, invariances, exact round trip."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.motion import FEATURE_NAMES, NUM_FEATURES, decode, encode
from beat2g1.motion.frame39 import JOINTS, ROT6D, VELOCITY, YAW_INCREMENT
from beat2g1.robot import JOINT_NAMES
from beat2g1.rotations import quat_wxyz_to_matrix

FPS = 30.0


def wandering_clip(robot, frames=600, yaw0=2.0):
    """Walks, turns through +-pi several times, sways and tilts; joints move within limits."""
    t = np.arange(frames) / FPS
    yaw = yaw0 + 1.3 * t + 0.8 * np.sin(2.0 * t)
    quat = Rotation.from_euler("ZYX", np.stack([yaw, 0.1 * np.sin(t), 0.05 * np.cos(3 * t)], 1)).as_quat(
        scalar_first=True)
    root = np.stack([3.0 + 0.4 * np.cos(0.5 * t) + 0.2 * t, -1.0 + 0.3 * np.sin(0.7 * t),
                     0.78 + 0.02 * np.sin(4.0 * t)], 1)
    q = robot.standing_joint_positions + 0.3 * np.sin(np.outer(t, np.linspace(0.5, 3.0, 29)))
    return root, quat, np.clip(q, robot.joint_lower, robot.joint_upper)


def test_layout_and_names():
    assert NUM_FEATURES == 39 and len(FEATURE_NAMES) == 39 and len(set(FEATURE_NAMES)) == 39
    assert FEATURE_NAMES[YAW_INCREMENT] == "yaw_increment"
    assert FEATURE_NAMES[JOINTS] == JOINT_NAMES
    assert ROT6D == slice(0, 6) and VELOCITY == slice(7, 10)


def test_round_trip_600_frames(robot):
    root, quat, q = wandering_clip(robot)
    frames = encode(root, quat, q, FPS)
    assert frames.shape == (600, 39)
    back = decode(frames, FPS, root_pos0=root[0])
    assert np.abs(back.root_pos - root).max() <= 1e-6
    assert np.abs(back.root_pos - root).max() <= 1e-10  # in fact: round-off only
    np.testing.assert_allclose(quat_wxyz_to_matrix(back.root_quat_wxyz), quat_wxyz_to_matrix(quat), atol=1e-12)
    np.testing.assert_array_equal(back.q, q)


def test_decode_default_start_is_standing_pelvis(robot):
    root, quat, q = wandering_clip(robot, frames=10)
    back = decode(encode(root, quat, q))
    np.testing.assert_allclose(back.root_pos[0], [0.0, 0.0, robot.standing_qpos[2]])
    np.testing.assert_allclose(back.root_pos - back.root_pos[0], root - root[0], atol=1e-12)


def test_straight_walk_along_heading(robot):
    """Base facing +y walking forward at 1.2 m/s: v_loc = (1.2, 0, 0), no yaw increment."""
    frames = 40
    quat = np.tile(Rotation.from_euler("z", np.pi / 2).as_quat(scalar_first=True), (frames, 1))
    root = np.stack([np.zeros(frames), 1.2 * np.arange(frames) / FPS, np.full(frames, 0.78)], 1)
    features = encode(root, quat, np.zeros((frames, 29)))
    np.testing.assert_allclose(features[:, VELOCITY], np.tile([1.2, 0.0, 0.0], (frames, 1)), atol=1e-12)
    np.testing.assert_allclose(features[:, YAW_INCREMENT], 0.0, atol=1e-15)
    np.testing.assert_allclose(features[:, ROT6D], np.tile([0, 1, 0, -1, 0, 0], (frames, 1)), atol=1e-15)


def test_constant_turn_rate_wraps(robot):
    """Turning at -2 rad/s from heading 3.0 crosses -pi/pi; the increment stays -2/fps."""
    frames = 120
    yaw = 3.0 - 2.0 * np.arange(frames) / FPS
    quat = Rotation.from_euler("z", yaw[:, None]).as_quat(scalar_first=True)
    features = encode(np.zeros((frames, 3)), quat, np.zeros((frames, 29)))
    np.testing.assert_allclose(features[:, YAW_INCREMENT], -2.0 / FPS, atol=1e-12)


def test_sideways_and_vertical_velocity_in_heading_frame(robot):
    """Heading 0.3 rad, moving along the base's left axis and up: v_loc = (0, 0.5, 0.2)."""
    frames = 5
    heading = 0.3
    left = np.array([-np.sin(heading), np.cos(heading), 0.0])
    root = np.outer(np.arange(frames) / FPS, 0.5 * left + [0, 0, 0.2])
    quat = np.tile(Rotation.from_euler("z", heading).as_quat(scalar_first=True), (frames, 1))
    features = encode(root, quat, np.zeros((frames, 29)))
    np.testing.assert_allclose(features[:, VELOCITY], np.tile([0.0, 0.5, 0.2], (frames, 1)), atol=1e-12)


def test_invariant_to_translation_and_yaw_except_orientation(robot):
    root, quat, q = wandering_clip(robot, frames=90)
    alpha = 1.1
    turn = Rotation.from_euler("z", alpha)
    moved_root = turn.apply(root) + [10.0, -4.0, 0.0]
    moved_quat = (turn * Rotation.from_quat(quat, scalar_first=True)).as_quat(scalar_first=True)
    a, b = encode(root, quat, q), encode(moved_root, moved_quat, q)
    np.testing.assert_allclose(b[:, 6:], a[:, 6:], atol=1e-12)
    assert np.abs(b[:, ROT6D] - a[:, ROT6D]).max() > 0.1


def test_first_frame_repeats_second_and_single_frame_is_zero(robot):
    root, quat, q = wandering_clip(robot, frames=5)
    features = encode(root, quat, q)
    np.testing.assert_array_equal(features[0, 6:10], features[1, 6:10])
    single = encode(root[:1], quat[:1], q[:1])
    np.testing.assert_array_equal(single[0, 6:10], 0.0)
    np.testing.assert_allclose(decode(single, root_pos0=root[0]).root_pos, root[:1])


def test_fps_scales_velocity_not_increment(robot):
    root, quat, q = wandering_clip(robot, frames=20)
    a, b = encode(root, quat, q, 30.0), encode(root, quat, q, 60.0)
    np.testing.assert_allclose(b[:, VELOCITY], 2 * a[:, VELOCITY])
    np.testing.assert_array_equal(b[:, YAW_INCREMENT], a[:, YAW_INCREMENT])
    np.testing.assert_allclose(decode(b, 60.0, root[0]).root_pos, root, atol=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: decode(np.zeros((5, 38))), r"frames: expected shape \(T, 39\), got \(5, 38\)"),
        (lambda: decode(np.full((5, 39), np.nan)), r"frames: 195 NaN/inf values"),
        (lambda: decode(np.zeros((5, 39))), r"degenerate"),
        (lambda: decode(np.tile(np.r_[1, 0, 0, 0, 1, 0, np.zeros(33)], (5, 1)), fps=0), r"fps: expected a positive"),
        (lambda: decode(np.tile(np.r_[1, 0, 0, 0, 1, 0, np.zeros(33)], (5, 1)), root_pos0=[0, 0]),
         r"root_pos0: expected shape \(T, 3\), got \(1, 2\)"),
        (lambda: encode(np.zeros((5, 3)), np.zeros((5, 4)), np.zeros((5, 29))), r"root_quat_wxyz: expected unit"),
        (lambda: encode(np.zeros((5, 3)), np.tile([1.0, 0, 0, 0], (5, 1)), np.zeros((5, 30))),
         r"q: expected shape \(5, 29\), got \(5, 30\)"),
        (lambda: encode(np.zeros((5, 3)), np.tile([1.0, 0, 0, 0], (5, 1)), np.zeros((5, 29)), fps=-1),
         r"fps: expected a positive"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()
