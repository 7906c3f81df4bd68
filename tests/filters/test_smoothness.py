import numpy as np

from filters.smoothness import statistics
from tests.filters.conftest import clip_of, standing_with


def test_cubic_root_path_has_constant_jerk(robot, config):
    frames, fps, a = 60, 30.0, 0.7
    t = np.arange(frames) / fps
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[:, 0] += a * t**3                                          # x''' = 6a for every body
    stats = statistics(clip_of(standing_with(robot, frames, root_pos=root), robot), config.smoothness)
    for key in ("jerk_mean_m_s3", "jerk_p99_m_s3", "jerk_max_m_s3"):
        assert abs(stats[f"smoothness.{key}"] - 6 * a) < 1e-6


def test_still_and_short_clips(robot, config):
    assert statistics(clip_of(standing_with(robot, 10), robot), config.smoothness)["smoothness.jerk_mean_m_s3"] < 1e-9
    assert statistics(clip_of(standing_with(robot, 3), robot), config.smoothness)["smoothness.jerk_p99_m_s3"] == 0.0


def test_single_frame_spike_has_the_finite_difference_jerk(robot, config):
    frames = 30
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[15, 1] += 0.001                                           # 1 mm displacement of one frame
    stats = statistics(clip_of(standing_with(robot, frames, root_pos=root), robot), config.smoothness)
    # third differences of a unit impulse are (1, -3, 3, -1): max 3 mm * 30^3
    assert abs(stats["smoothness.jerk_max_m_s3"] - 3 * 0.001 * 30**3) < 1e-6
    # 4 of the 27 windows see the impulse: mean = (1 + 3 + 3 + 1) mm / 27 * 30^3 for every body
    assert abs(stats["smoothness.jerk_mean_m_s3"] - 8 * 0.001 / 27 * 30**3) < 1e-6
