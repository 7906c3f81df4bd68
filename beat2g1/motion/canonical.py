"""Clip canonicalisation (paper, "Datasets and Preprocessing"): initial yaw removed, start at the
origin, and a clip-wise vertical offset that grounds the soles: by default the lowest sole point over the
clip touches the ground; given the frames on which each foot is planted, the median height of those feet's
lowest sole points is put at z = 0 instead (a single low frame -- a crouch, a glitch -- cannot then lift
every other frame off the floor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.motion.robot_motion import FPS, RobotMotion
from beat2g1.robot import G1, fk, load_g1
from beat2g1.rotations import heading, matrix_to_quat_wxyz, quat_wxyz_to_matrix, rotation_z


@dataclass(frozen=True)
class Canonicalization:
    """What :func:`canonicalize` applied: ``p' = Rz(-yaw) (p - p0_xy) + (0, 0, ground_offset)``.

    Attributes:
        yaw: initial heading removed, rad (rotation about +z through the first root position).
        origin: ``(3,)`` the point moved to ``(0, 0, *)``: frame-0 root x, y and z = 0.
        ground_offset: vertical shift in metres that grounds the soles.
        ground_method: ``"lowest sole point"`` or ``"planted frames"`` (how ``ground_offset`` was found).
    """

    yaw: float
    origin: np.ndarray
    ground_offset: float
    ground_method: str = "lowest sole point"

    def to_dict(self) -> dict:
        return {"yaw": self.yaw, "origin": self.origin.tolist(), "ground_offset": self.ground_offset,
                "ground_method": self.ground_method}


def canonicalize(
    root_pos: np.ndarray,
    root_quat_wxyz: np.ndarray,
    q: np.ndarray,
    fps: float = FPS,
    robot: G1 | None = None,
    planted: np.ndarray | None = None,
) -> tuple[RobotMotion, Canonicalization]:
    """Remove the initial heading, move frame 0's root above the origin, and ground the soles.

    The rotation ``Rz(-psi_0)`` (``psi_0`` = heading of the frame-0 base, see
    :func:`beat2g1.rotations.heading`) is applied about the vertical line through the frame-0 root,
    to positions and orientations alike, so all later root dynamics are preserved.  The vertical
    offset is ``-min_{t, sole point} z``, computed by forward kinematics over the whole clip, or, with
    ``planted (T, 2)`` (bool, left/right foot planted) holding any frame, ``-median`` of the planted feet's
    lowest sole point heights; it is unaffected by the yaw rotation and horizontal shift.

    Returns:
        The canonical motion and the transform that was applied.
    """
    robot = robot or load_g1()
    motion = RobotMotion(root_pos, root_quat_wxyz, q, fps)
    rotation = quat_wxyz_to_matrix(motion.root_quat_wxyz)
    yaw = float(heading(rotation[0]))
    undo = rotation_z(-yaw)
    origin = np.array([motion.root_pos[0, 0], motion.root_pos[0, 1], 0.0])
    feet = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot).sole_points[..., 2].min(axis=2)  # (T, 2)
    if planted is not None and np.any(planted):
        lowest, method = float(np.median(feet[np.asarray(planted, dtype=bool)])), "planted frames"
    else:
        lowest, method = float(feet.min()), "lowest sole point"
    positions = (motion.root_pos - origin) @ undo.T
    positions[:, 2] -= lowest
    canonical = RobotMotion(positions, matrix_to_quat_wxyz(undo @ rotation), motion.q, motion.fps)
    return canonical, Canonicalization(yaw=yaw, origin=origin, ground_offset=-lowest, ground_method=method)
