import numpy as np
import pytest

from filters import decide
from filters.high_frequency import statistics
from filters.statistics import clip_statistics
from tests.filters.conftest import clip_of, standing_with


def oscillating(robot, hz: float, frames: int = 300, amplitude: float = 0.1):
    q = np.tile(robot.standing_joint_positions, (frames, 1))
    t = np.arange(frames) / 30.0
    for name in ("left_elbow_joint", "right_shoulder_roll_joint"):
        q[:, robot.joint_index(name)] += amplitude * np.sin(2 * np.pi * hz * t + 0.3)
    return clip_of(standing_with(robot, frames, q), robot)


def test_12_hz_oscillation_trips_the_rule_and_2_hz_does_not(robot, config):
    fast = clip_statistics(oscillating(robot, 12.0), config)
    slow = clip_statistics(oscillating(robot, 2.0), config)
    assert fast["high_frequency.energy_share"] > 0.99
    assert fast["high_frequency.worst_joint"] in ("left_elbow_joint", "right_shoulder_roll_joint")
    assert slow["high_frequency.energy_share"] < 1e-3
    assert "high_frequency.energy_share" in [f.rule for f in decide(fast, config).failures]
    assert "high_frequency" not in decide(slow, config).failed_filters


def test_tremor_on_gestures_is_detected(robot, config):
    from filters.synthetic import gesture_motion
    motion = gesture_motion(300, seed=3, robot=robot)
    clean = statistics(clip_of(motion, robot), config.high_frequency)["high_frequency.energy_share"]
    q = motion.q.copy()
    t = np.arange(300) / 30.0
    q[:, robot.joint_index("left_shoulder_pitch_joint")] += np.radians(4.0) * np.sin(2 * np.pi * 10.0 * t)
    shaky = statistics(clip_of(standing_with(robot, 300, q, motion.root_pos), robot), config.high_frequency)
    assert clean < 0.01 < config.high_frequency.energy_share < shaky["high_frequency.energy_share"]


def test_still_clip_and_parameters(robot, config):
    still = statistics(clip_of(standing_with(robot, 50), robot), config.high_frequency)
    assert still["high_frequency.energy_share"] == 0.0 and still["high_frequency.worst_joint"] == ""
    assert clip_statistics(clip_of(standing_with(robot, 50), robot), config)["high_frequency.cutoff_hz"] == 6.0
    position = config.high_frequency.replace(signal="position", window="none")
    assert statistics(oscillating(robot, 12.0), position)["high_frequency.energy_share"] > 0.9
    with pytest.raises(ValueError, match="Nyquist"):
        statistics(oscillating(robot, 2.0), config.high_frequency.replace(cutoff_hz=15.0))
