import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from filters.joint_continuity import statistics
from filters.registry import get
from tests.filters.conftest import clip_of, standing_with


def test_step_jump_reports_its_size_frame_and_joint(robot, config):
    q = np.tile(robot.standing_joint_positions, (30, 1))
    j = robot.joint_index("right_shoulder_pitch_joint")
    q[12:, j] += 0.3
    stats = statistics(clip_of(standing_with(robot, 30, q), robot), config.joint_continuity)
    assert abs(stats["joint_continuity.max_jump_rad"] - 0.3) < 1e-12
    assert stats["joint_continuity.jump_joint"] == "right_shoulder_pitch_joint"
    assert stats["joint_continuity.jump_frame"] == 12
    # central difference across the step: 0.3 rad over two frames at 30 fps
    assert abs(stats["joint_continuity.max_speed_rad_s"] - 0.3 * 30 / 2) < 1e-9


def test_ramp_speed_and_root_jump_and_turn(robot, config):
    frames = 20
    q = np.tile(robot.standing_joint_positions, (frames, 1))
    j = robot.joint_index("left_wrist_yaw_joint")
    q[:, j] = np.linspace(-0.5, 0.45, frames)                        # 0.05 rad/frame = 1.5 rad/s
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[10:, 0] += 0.2
    angle = np.where(np.arange(frames) >= 15, 0.4, 0.0)
    quat = np.column_stack([np.cos(angle / 2), np.zeros(frames), np.zeros(frames), np.sin(angle / 2)])
    stats = statistics(clip_of(RobotMotion(root, quat, q), robot), config.joint_continuity)
    assert abs(stats["joint_continuity.max_speed_rad_s"] - 1.5) < 1e-9
    assert abs(stats["joint_continuity.root_max_jump_m"] - 0.2) < 1e-12
    assert abs(stats["joint_continuity.root_max_turn_rad"] - 0.4) < 1e-7


def test_single_frame_clip(robot, config):
    stats = statistics(clip_of(standing_with(robot, 1), robot), config.joint_continuity)
    assert stats["joint_continuity.max_jump_rad"] == 0.0 and stats["joint_continuity.jump_frame"] == -1


def test_too_fast_but_continuous_is_the_torque_filters_and_a_jump_is_a_glitch(robot, config):
    """The split of the speed rules: a 3.5 Hz, 1.3 rad wrist-yaw flap (peak 28.6 rad/s, 0.94 rad/frame; 2.5
    cycles, ramped in and out over a quarter cycle, at rest at the clip's edges) is continuous, so
    joint_continuity keeps it, and the torque filter drops it against the wrist's own 4010 motor (22 rad/s);
    a one-frame 1.5 rad spike is a glitch that joint_continuity drops."""
    frames = 60
    tau = np.arange(frames) / 30.0 - 0.5
    ramp, span = 0.25 / 3.5, 2.5 / 3.5
    envelope = np.clip(tau / ramp, 0, 1) ** 2 * (3 - 2 * np.clip(tau / ramp, 0, 1)) \
        * np.clip((span - tau) / ramp, 0, 1) ** 2 * (3 - 2 * np.clip((span - tau) / ramp, 0, 1))
    q = np.tile(robot.standing_joint_positions, (frames, 1))
    j = robot.joint_index("left_wrist_yaw_joint")
    q[:, j] += 1.3 * np.sin(2 * np.pi * 3.5 * tau) * envelope
    flap = clip_of(standing_with(robot, frames, q), robot)
    thresholds = config.thresholds()
    stats = statistics(flap, config.joint_continuity)
    assert 0.9 < stats["joint_continuity.max_jump_rad"] < thresholds["joint_continuity.max_jump_rad"]
    assert stats["joint_continuity.max_speed_rad_s"] > 22.0        # faster than the motor, yet no rule here
    assert thresholds["joint_continuity.max_speed_rad_s"] == np.inf
    torque = get("torque").statistics(flap, config.section("torque"))
    assert torque["torque.velocity_peak_ratio"] == pytest.approx(2 * np.pi * 3.5 * 1.3 / 22.0, rel=0.08)
    assert torque["torque.velocity_peak_ratio"] > thresholds["torque.velocity_peak_ratio"] == 1.0
    assert torque["torque.worst_joint"] == "left_wrist_yaw_joint"
    q = np.tile(robot.standing_joint_positions, (frames, 1))
    q[30, j] += 1.5
    glitch = statistics(clip_of(standing_with(robot, frames, q), robot), config.joint_continuity)
    assert glitch["joint_continuity.max_jump_rad"] == pytest.approx(1.5)
    assert glitch["joint_continuity.max_jump_rad"] > thresholds["joint_continuity.max_jump_rad"]
