"""Body positions the metrics are computed on (paper, "Evaluation Metrics").

* **fixed-base** positions, for Div, MM and BA: forward kinematics with the base rotation and translation
  held fixed (root at the origin, identity orientation), so the metrics see the gesture, not the path;
* **world** positions, for jerk and the foot metrics: the reconstructed world motion as it is.
"""

from __future__ import annotations

import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.robot import G1, BodyPoses, fk, load_g1


def fixed_base_positions(motion: RobotMotion, robot: G1 | None = None) -> np.ndarray:
    """``(T, 30, 3)`` body positions in metres with the base at the origin and unrotated."""
    frames = motion.num_frames
    poses = fk(np.zeros((frames, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)), motion.q, robot or load_g1(),
               sole_points=False)
    return poses.positions


def world_poses(motion: RobotMotion, robot: G1 | None = None) -> BodyPoses:
    """World body poses and sole points of the motion as given."""
    return fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot or load_g1(), sole_points=True)
