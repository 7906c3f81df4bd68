import numpy as np

from beat2g1.motion import RobotMotion
from filters.joint_continuity import statistics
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
