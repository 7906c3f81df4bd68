"""Torque filter: a standing clip is within the motors; the statistics name the worst joint; real motion (a
kick) has its statistics stated."""

import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from filters.clip import ClipKinematics
from filters.config import default_config
from filters.registry import get
from tests.filters.test_balance import kick_clip


def test_standing_within_limits(robot):
    motion = RobotMotion.from_qpos(np.tile(robot.standing_qpos, (40, 1)))
    row = get("torque").statistics(ClipKinematics.from_motion(motion, 40 / 30, robot),
                                   default_config().section("torque"))
    assert 0.0 < row["torque.torque_peak_ratio"] < 0.5 and row["torque.over_limit_share"] == 0.0
    assert row["torque.worst_joint"] in robot.joint_names and row["torque.unlimited_joints"] == 0


def test_fast_elbow_goes_over_its_motor(robot):
    qpos = np.tile(robot.standing_qpos, (60, 1))
    t = np.arange(60) / 30.0
    qpos[:, 7 + robot.joint_index("left_elbow_joint")] += 0.6 * np.sin(2 * np.pi * 6.0 * t)
    row = get("torque").statistics(ClipKinematics.from_motion(RobotMotion.from_qpos(qpos), 2.0, robot),
                                   default_config().section("torque"))
    assert row["torque.velocity_peak_ratio"] > 0.2
    assert row["torque.worst_joint"].startswith("left_")


def test_real_kick_torque_statistics():
    """PHUMA's kick (tests/filters/test_balance.py's clip), retargeted (v4: the motor table's joint speeds are
    bounds of the solve, the refinement penalises acceleration, the ZMP is planned inside the feet): the stance ankle
    pitch needs 0.91x its motor's torque at the peak (v3: 0.96x), the fastest joint 0.32x its motor's speed (v3:
    0.39x), no frame over a limit, so the torque filter keeps it (retargeted by v2 the kicking hip needed 1.16x its
    88 N·m and a joint moved 1.15x its speed)."""
    clip = kick_clip()
    row = get("torque").statistics(clip, default_config().section("torque"))
    assert row["torque.torque_peak_ratio"] == pytest.approx(0.91, abs=0.04)
    assert row["torque.velocity_peak_ratio"] == pytest.approx(0.32, abs=0.03)
    assert row["torque.over_limit_share"] == 0.0
    assert row["torque.worst_joint"] == "right_ankle_pitch_joint" and row["torque.unlimited_joints"] == 0
