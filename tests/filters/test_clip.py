import numpy as np
import pytest

from beat2g1.robot import fk
from filters import ClipKinematics
from filters.synthetic import standing_motion


def test_from_motion_computes_kinematics_once(robot):
    motion = standing_motion(5, robot)
    clip = ClipKinematics.from_motion(motion, 0.2, robot)
    assert clip.num_frames == 5 and clip.fps == 30.0 and clip.audio_seconds == 0.2
    np.testing.assert_allclose(clip.poses.positions, fk(motion.root_pos, motion.root_quat_wxyz, motion.q,
                                                         robot).positions)


def test_mismatched_poses_and_bad_audio_are_rejected(robot):
    motion = standing_motion(5, robot)
    other = fk(motion.root_pos[:3], motion.root_quat_wxyz[:3], motion.q[:3], robot)
    with pytest.raises(ValueError, match=r"poses: expected body positions of shape \(5, 30, 3\)"):
        ClipKinematics(motion, other, 0.2, robot)
    no_soles = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot, sole_points=False)
    with pytest.raises(ValueError, match="sole points are missing"):
        ClipKinematics(motion, no_soles, 0.2, robot)
    with pytest.raises(ValueError, match="audio_seconds"):
        ClipKinematics.from_motion(motion, float("nan"), robot)
