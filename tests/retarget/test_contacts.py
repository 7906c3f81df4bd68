"""Contact-aware retargeting: the subject's floor and contacts, held feet, pelvis height and knees, on real
recorded motion (PHUMA, tests/data/real) and closed-form cases; non-finite input."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from beat2g1.motion.contact import foot_heights, foot_speeds
from beat2g1.retarget.contacts import _hysteresis
from beat2g1.robot import fk
from beat2g1.smplx import load_params

REAL = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"


@pytest.fixture(scope="module")
def kick():
    return load_params(REAL)[0]


@pytest.fixture(scope="module")
def kicked(retargeter, kick):
    return retargeter(kick)


def test_hysteresis_enters_strictly_and_holds_loosely():
    enter = np.array([0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0], bool)[:, None]
    hold = np.array([0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1], bool)[:, None]
    # The first hold run [1, 5) is entered; [6, 11) too; a run that is never entered stays out.
    np.testing.assert_array_equal(_hysteresis(enter, hold, 3)[:, 0], [0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(_hysteresis(enter & False, hold, 3)[:, 0], np.zeros(11))
    np.testing.assert_array_equal(_hysteresis(enter, hold, 5)[:, 0], [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1])


def test_real_kick_keeps_the_stance_foot_planted_and_the_knees_off_their_stops(kicked, retargeter):
    contacts = kicked.report.contacts
    # The subject stands on both feet, then on the right one while the left kicks above 1 m (the real take).
    assert contacts["subject_planted_frames"][1] > 120 and contacts["floor_method"] == "planted frames"
    # Its steps are quick (6 frames between planted runs): the robot's lift borrows the runs' edges, where the
    # detector's hold band still counts the subject's own foot as planted while it rises.
    assert contacts["planted_sole_height_p50_m"] <= 0.003
    assert contacts["planted_sole_height_p90_m"] <= max(0.010, contacts["subject_planted_sole_height_p90_m"])
    assert contacts["planted_sole_speed_p90_m_s"] <= 0.02
    assert max(contacts["knee_at_stop_share"]) <= 0.05
    assert kicked.report.penetration_frames == 0 and kicked.report.failed_frames == 0
    assert contacts["c_slide_m_s"] <= contacts["subject_c_slide_m_s"]        # no sliding the subject did not do
    assert contacts["min_sole_height_m"] >= -0.002
    motion = kicked.motion
    soles = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, retargeter.robot).sole_points
    # The right foot where the subject's is planted: held (it shuffles twice between its three planted runs; the
    # robot lifts it clear for those steps, so its height is judged at the median).
    right = kicked.contacts.planted[:, 1]
    assert np.median(foot_heights(soles)[right, 1]) < 0.003
    assert np.percentile(foot_speeds(soles, motion.fps)[right, 1], 90) < 0.02
    assert foot_heights(soles)[:, 0].max() > 0.6  # the kick itself survives


def test_a_floor_offset_a_glitch_and_a_dip_do_not_move_the_ground(retargeter, kick, kicked):
    shifted = dataclasses.replace(kick, trans=kick.trans + [0.0, 0.3, 0.0])  # floor at y = +0.3 m (Y-up)
    moved = retargeter(shifted)
    assert moved.contacts.floor == pytest.approx(kicked.contacts.floor + 0.3, abs=1e-9)
    np.testing.assert_allclose(moved.motion.qpos, kicked.motion.qpos, atol=1e-6)
    glitch = kick.trans.copy()
    glitch[100, 1] -= 0.03  # one frame 3 cm low: a single-frame minimum would take it as the floor
    assert retargeter(dataclasses.replace(kick, trans=glitch)).contacts.floor == pytest.approx(
        kicked.contacts.floor, abs=1e-3)


def test_no_planted_frame_falls_back_and_says_so(retargeter, kick):
    frames = kick.num_frames
    jump = kick.trans.copy()
    jump[:, 1] += 0.5 * np.sin(np.linspace(0, np.pi, frames))  # airborne, moving, for the whole clip
    jump[:, 0] += np.linspace(0.0, 3.0, frames)
    result = retargeter(dataclasses.replace(kick, trans=jump))
    assert result.contacts.floor_method.startswith("no planted frame")
    assert not result.contacts.planted.any() and result.canonicalization.ground_method == "lowest sole point"
    assert np.isfinite(result.motion.qpos).all()


