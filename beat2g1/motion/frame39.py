"""The paper's 39-D motion frame, eq. (2): ``r_t = [rho_t, dpsi_t, v_t^loc, q_t]``.

=========  =====  ======================================================================
features   width  meaning (units)
=========  =====  ======================================================================
0:6        6      ``rho_t``: base orientation, first two columns of ``R_t`` (6-D, Zhou et al.)
6          1      ``dpsi_t``: heading increment ``wrap(psi_t - psi_{t-1})`` (rad per frame)
7:10       3      ``v_t^loc``: base velocity ``Rz(psi_t)^T (p_t - p_{t-1}) fps`` (m/s, heading frame)
10:39      29     ``q_t``: joint angles (rad), official G1 order
=========  =====  ======================================================================

Differencing scheme: ``psi_t = atan2(R_t[1, 0], R_t[0, 0])`` is the heading of the base x-axis.
Increments and velocities are *backward* differences, expressed in the heading frame of the later
frame ``t``.  Frame 0 has no predecessor; it repeats frame 1's ``dpsi`` and ``v`` so that the sequence
has no artificial step at its start (zeros for a one-frame clip), and :func:`decode` ignores them.

Decoding integrates the increments, starting from the heading of ``rho_0`` and from ``root_pos0``
(the representation stores no absolute position):

    psi_t = psi_0 + sum_{k=1..t} dpsi_k,      p_t = p_{t-1} + Rz(psi_t) v_t / fps,

while the orientation of frame ``t`` is read from ``rho_t`` by Gram-Schmidt.  ``rho`` carries the full
orientation (heading included); the translation follows the integrated ``dpsi``, so a generated
sequence moves along the path its own increments describe.  ``decode(encode(x))`` reproduces ``x`` to
round-off (about 1e-13 m over 600 frames).  ``root_pos0`` defaults to ``(0, 0, h)``, ``h`` the pelvis
height of the G1 standing pose with the soles on the ground.
"""

from __future__ import annotations

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.motion.robot_motion import FPS, RobotMotion, check_fps
from beat2g1.robot import JOINT_NAMES, NUM_JOINTS, load_g1
from beat2g1.rotations import (
    heading,
    matrix_to_quat_wxyz,
    matrix_to_rot6d,
    quat_wxyz_to_matrix,
    rot6d_to_matrix,
    rotation_z,
    wrap_angle,
)

ROT6D = slice(0, 6)
YAW_INCREMENT = 6
VELOCITY = slice(7, 10)
JOINTS = slice(10, 10 + NUM_JOINTS)
NUM_FEATURES = 10 + NUM_JOINTS

FEATURE_NAMES: tuple[str, ...] = (
    "base_x_axis_x", "base_x_axis_y", "base_x_axis_z",
    "base_y_axis_x", "base_y_axis_y", "base_y_axis_z",
    "yaw_increment",
    "base_velocity_forward", "base_velocity_left", "base_velocity_up",
    *JOINT_NAMES,
)


def _heading_frame_velocity(root_pos: np.ndarray, psi: np.ndarray, fps: float) -> np.ndarray:
    """Backward-difference base velocity ``(T-1, 3)`` in the heading frame of the later frame."""
    step = np.diff(root_pos, axis=0) * fps
    c, s = np.cos(psi[1:]), np.sin(psi[1:])
    return np.stack([c * step[:, 0] + s * step[:, 1], -s * step[:, 0] + c * step[:, 1], step[:, 2]], axis=1)


def encode(root_pos: np.ndarray, root_quat_wxyz: np.ndarray, q: np.ndarray, fps: float = FPS) -> np.ndarray:
    """G1 configuration trajectory -> ``(T, 39)`` frames (see the module docstring).

    Args:
        root_pos: ``(T, 3)`` pelvis position, metres.
        root_quat_wxyz: ``(T, 4)`` unit pelvis orientation.
        q: ``(T, 29)`` joint angles, rad.
        fps: frames per second (the dataset uses 30).

    Raises:
        ValueError: wrong shapes, NaN/inf, non-unit quaternions, or a bad fps.
    """
    motion = RobotMotion(root_pos, root_quat_wxyz, q, fps)
    rotation = quat_wxyz_to_matrix(motion.root_quat_wxyz)
    psi = heading(rotation)
    frames = np.empty((motion.num_frames, NUM_FEATURES))
    frames[:, ROT6D] = matrix_to_rot6d(rotation)
    frames[:, JOINTS] = motion.q
    if motion.num_frames == 1:
        frames[:, YAW_INCREMENT] = 0.0
        frames[:, VELOCITY] = 0.0
        return frames
    frames[1:, YAW_INCREMENT] = wrap_angle(np.diff(psi))
    frames[1:, VELOCITY] = _heading_frame_velocity(motion.root_pos, psi, motion.fps)
    frames[0, YAW_INCREMENT] = frames[1, YAW_INCREMENT]
    frames[0, VELOCITY] = frames[1, VELOCITY]
    return frames


def decode(frames: np.ndarray, fps: float = FPS, root_pos0: np.ndarray | None = None) -> RobotMotion:
    """``(T, 39)`` frames -> G1 configuration trajectory, integrating heading and velocity.

    Args:
        frames: ``(T, 39)`` features in :data:`FEATURE_NAMES` order (denormalised).
        fps: frames per second the velocities were computed at.
        root_pos0: ``(3,)`` pelvis position of frame 0 in metres; default ``(0, 0, h_standing)``.

    Raises:
        ValueError: wrong shape, NaN/inf, a degenerate 6-D rotation, or a bad fps/root_pos0.
    """
    frames = as_frames("frames", frames, NUM_FEATURES)
    fps = check_fps(fps)
    if root_pos0 is None:
        root_pos0 = load_g1().standing_root_position
    start = as_frames("root_pos0", np.reshape(root_pos0, (1, -1)), 3)[0]
    rotation = rot6d_to_matrix(frames[:, ROT6D])
    psi = heading(rotation[0]) + np.concatenate([[0.0], np.cumsum(frames[1:, YAW_INCREMENT])])
    step = np.einsum("tij,tj->ti", rotation_z(psi[1:]), frames[1:, VELOCITY]) / fps
    root_pos = start + np.concatenate([np.zeros((1, 3)), np.cumsum(step, axis=0)])
    return RobotMotion(root_pos, matrix_to_quat_wxyz(rotation), frames[:, JOINTS], fps)
