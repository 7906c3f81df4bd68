import numpy as np

from filters import decide
from filters.foot_contact import runs, statistics
from filters.statistics import clip_statistics
from tests.filters.conftest import clip_of, standing_with


def test_sliding_planted_foot_reports_its_speed(robot, config):
    frames, speed = 90, 0.3                                        # whole standing robot glides at 0.3 m/s
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[:, 0] += speed * np.arange(frames) / 30.0
    clip = clip_of(standing_with(robot, frames, root_pos=root), robot)
    stats = statistics(clip, config.foot_contact)
    assert stats["foot_contact.contact_intervals"] == 2            # one per foot, the whole clip
    assert abs(stats["foot_contact.slide_mean_m_s"] - speed) < 1e-9
    assert abs(stats["foot_contact.slide_max_m_s"] - speed) < 1e-9
    assert stats["foot_contact.float_frames"] == 0
    assert [f.rule for f in decide(clip_statistics(clip, config), config).failures] == ["foot_contact.slide_mean_m_s"]


def test_standing_still_is_clean(robot, config):
    stats = statistics(clip_of(standing_with(robot, 30), robot), config.foot_contact)
    assert stats["foot_contact.slide_mean_m_s"] < 1e-12
    assert abs(stats["foot_contact.lowest_sole_z_m"]) < 1e-12 and stats["foot_contact.penetration_m"] < 1e-12


def test_one_sliding_foot_among_two_intervals(robot, config):
    # Only the left foot moves (left hip yaw turns slowly): its sole points slide, the right foot's do not.
    frames = 60
    q = np.tile(robot.standing_joint_positions, (frames, 1))
    q[:, robot.joint_index("left_hip_yaw_joint")] = np.linspace(0.0, 0.3, frames)
    stats = statistics(clip_of(standing_with(robot, frames, q), robot), config.foot_contact)
    assert stats["foot_contact.contact_intervals"] == 2
    assert 0.0 < stats["foot_contact.slide_mean_m_s"] < stats["foot_contact.slide_max_m_s"]
    assert abs(stats["foot_contact.slide_mean_m_s"] - stats["foot_contact.slide_max_m_s"] / 2) < 1e-9


def test_floating_and_penetration(robot, config):
    frames = 60
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[20:50, 2] += 0.05                                         # 30 frames with both feet 5 cm up
    stats = statistics(clip_of(standing_with(robot, frames, root_pos=root), robot), config.foot_contact)
    assert stats["foot_contact.float_frames"] == 30 and stats["foot_contact.longest_float_frames"] == 30
    assert abs(stats["foot_contact.longest_float_s"] - 1.0) < 1e-12
    root = np.tile(robot.standing_root_position, (frames, 1))
    root[:, 2] -= 0.03
    stats = statistics(clip_of(standing_with(robot, frames, root_pos=root), robot), config.foot_contact)
    assert abs(stats["foot_contact.penetration_m"] - 0.03) < 1e-9


def test_runs():
    starts, stops = runs(np.array([1, 1, 0, 1, 0, 0, 1, 1, 1], dtype=bool))
    assert starts.tolist() == [0, 3, 6] and stops.tolist() == [2, 4, 9]
    assert runs(np.zeros(4, dtype=bool))[0].size == 0
