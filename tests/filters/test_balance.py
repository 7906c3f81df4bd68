"""Balance filter: a standing clip is balanced, a floating one is counted unsupported; real motion (a kick)
has its statistics stated."""

import functools
import tempfile
from pathlib import Path

import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from beat2g1.retarget import Retargeter
from beat2g1.robot import load_g1
from beat2g1.smplx import load_body_model, load_params, write_standin_body_model
from filters.clip import ClipKinematics
from filters.config import default_config
from filters.registry import get


def standing(robot, frames=60):
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    return RobotMotion.from_qpos(qpos)


def test_standing_is_balanced(robot):
    clip = ClipKinematics.from_motion(standing(robot), 2.0, robot)
    row = get("balance").statistics(clip, default_config().section("balance"))
    assert row["balance.com_outside_share"] == 0.0 and row["balance.zmp_outside_share"] == 0.0
    assert row["balance.pulling_frames"] == 0 and row["balance.unsupported_frames"] == 0


def test_floating_clip_counts_unsupported_frames(robot):
    motion = standing(robot)
    lifted = RobotMotion(motion.root_pos + [0, 0, 0.3], motion.root_quat_wxyz, motion.q)
    row = get("balance").statistics(ClipKinematics.from_motion(lifted, 2.0, robot),
                                    default_config().section("balance"))
    assert row["balance.unsupported_frames"] == 60 and row["balance.zmp_outside_share"] == 1.0
    assert row["balance.com_worst_outside_m"] == 0.0


REAL = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"


@functools.lru_cache(maxsize=1)
def kick_clip() -> ClipKinematics:
    """Real recorded motion: PHUMA's kick (tests/data/real, 146 frames at 30 fps) retargeted by the default
    retargeter through the stand-in body model (as tests/retarget/test_contacts.py does), once per process."""
    with tempfile.TemporaryDirectory() as folder:
        body = load_body_model(write_standin_body_model(Path(folder) / "standin.npz"))
    motion = Retargeter(body)(load_params(REAL)[0]).motion
    return ClipKinematics.from_motion(motion, motion.duration, load_g1())


def test_real_kick_balance_statistics():
    """A kick stands on one foot and swings the other leg: retargeted by v4 (its ZMP planned inside the planted
    feet, beat2g1.retarget.balance), the ZMP leaves the robot's soles on 15 of its 146 frames (10 %: the 5 frames of a
    quick step with no sole in the contact band count as outside, the others by up to 8 cm; v3: 57 frames, by up to
    59 cm at the swing's fastest), the CoM on 49 (34 %, by up to 14 cm: it swings over the stance foot as the kick
    does; v3: 55, 16 cm); the floor never has to pull.  Both shares stay under the balance rules."""
    clip = kick_clip()
    assert clip.num_frames == 146
    row = get("balance").statistics(clip, default_config().section("balance"))
    assert row["balance.com_outside_share"] * 146 == pytest.approx(49, abs=3)
    assert row["balance.com_worst_outside_m"] == pytest.approx(0.144, abs=0.015)
    assert row["balance.zmp_outside_share"] * 146 == pytest.approx(15, abs=3)
    assert row["balance.zmp_worst_outside_m"] == pytest.approx(0.08, abs=0.02)
    assert row["balance.pulling_frames"] == 0 and row["balance.unsupported_frames"] == pytest.approx(5, abs=2)
    thresholds = default_config().thresholds()
    assert row["balance.com_outside_share"] < thresholds["balance.com_outside_share"]
    assert row["balance.zmp_outside_share"] < thresholds["balance.zmp_outside_share"]
