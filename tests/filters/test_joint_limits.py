import numpy as np

from filters import decide
from filters.joint_limits import statistics
from filters.statistics import clip_statistics
from tests.filters.conftest import clip_of, standing_with


def test_joint_driven_past_its_limit_reports_the_excess(robot, config):
    q = np.tile(robot.standing_joint_positions, (40, 1))
    j = robot.joint_index("left_elbow_joint")
    q[10:20, j] = robot.joint_upper[j] + np.linspace(0.0, 0.1, 10)   # peaks 0.1 rad past the upper limit
    stats = statistics(clip_of(standing_with(robot, 40, q), robot), config.joint_limits)
    assert abs(stats["joint_limits.max_violation_rad"] - 0.1) < 1e-12
    assert stats["joint_limits.worst_joint"] == "left_elbow_joint"
    assert stats["joint_limits.violation_frames"] == 9                # the first ramp frame is exactly at the limit
    assert abs(stats["joint_limits.violation_rad.left_elbow_joint"] - 0.1) < 1e-12
    assert stats["joint_limits.violation_rad.right_elbow_joint"] == 0.0
    assert stats["joint_limits.near_limit_frames"] == 10               # margin 0.02 rad: at and past the limit


def test_lower_limit_and_inside_limits(robot, config):
    q = np.tile(robot.standing_joint_positions, (10, 1))
    j = robot.joint_index("waist_roll_joint")
    q[3, j] = robot.joint_lower[j] - 0.05
    stats = statistics(clip_of(standing_with(robot, 10, q), robot), config.joint_limits)
    assert abs(stats["joint_limits.max_violation_rad"] - 0.05) < 1e-12
    inside = statistics(clip_of(standing_with(robot, 10), robot), config.joint_limits)
    assert inside["joint_limits.max_violation_rad"] == 0.0 and inside["joint_limits.worst_joint"] == ""
    assert inside["joint_limits.near_limit_fraction"] == 0.0


def test_rule_uses_the_tolerance(robot, config):
    q = np.tile(robot.standing_joint_positions, (10, 1))
    j = robot.joint_index("left_wrist_roll_joint")
    q[:, j] = robot.joint_upper[j] + 0.005                           # within the 0.01 rad tolerance
    row = clip_statistics(clip_of(standing_with(robot, 10, q), robot), config)
    assert decide(row, config).keep
    row["joint_limits.max_violation_rad"] = 0.1
    assert [f.rule for f in decide(row, config).failures] == ["joint_limits.max_violation_rad"]
