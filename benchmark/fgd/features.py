"""Per-body node features of G1 motion for the FGD encoder, and fixed-length windows of them.

Node ``j`` of frame ``t`` has 6 channels:

* body ``j >= 1``: fixed-base position ``p_j(t)`` (m) -- forward kinematics with the pelvis at the origin and
  unrotated (:func:`benchmark.metrics.fixed_base_positions`) -- and its velocity ``fps * gradient_t p_j`` (m/s,
  ``np.gradient``: central differences inside, one-sided at the ends);
* the pelvis (node 0, always at the origin in fixed base): the world up axis in the pelvis frame, ``R(t)^T e_z``
  (unit vector, the third row of ``R``; it carries roll and pitch, not yaw), and the base linear velocity in
  the heading frame, ``Rz(psi(t))^T fps * gradient_t p_root`` (m/s), ``psi = atan2(R10, R00)``
  (:func:`beat2g1.rotations.heading`), so a walk has the same features whichever way the robot faces.
"""

from __future__ import annotations

import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.robot import G1, load_g1
from beat2g1.rotations import heading, quat_wxyz_to_matrix
from benchmark.metrics.positions import fixed_base_positions

#: Channels per node: 3 position-like (m or unit vector) then 3 velocity (m/s).
NODE_CHANNELS = 6


def _time_derivative(values: np.ndarray, fps: float) -> np.ndarray:
    """``fps * np.gradient(values, axis=0)``; zeros for a single frame (no neighbour to difference with)."""
    if values.shape[0] < 2:
        return np.zeros_like(values)
    return np.gradient(values, axis=0) * fps


def node_features(motion: RobotMotion, robot: G1 | None = None, positions: np.ndarray | None = None) -> np.ndarray:
    """``(T, 30, 6)`` float32 node features of ``motion``, node ``j`` = ``robot.body_names[j]``.

    Channels (see the module docstring): bodies 1..29 get ``[p_j, dp_j/dt]`` in the fixed-base frame
    (m, m/s); the pelvis gets ``[R^T e_z, Rz(psi)^T dp_root/dt]`` (unit vector, m/s, heading frame).
    Time derivatives are ``np.gradient`` along frames times ``motion.fps``.  ``positions`` are the motion's
    fixed-base body positions ``(T, 30, 3)`` (m) when the caller already has them (computed when None).
    """
    robot = robot or load_g1()
    if positions is None:
        positions = fixed_base_positions(motion, robot)  # (T, 30, 3) m
    out = np.empty((motion.num_frames, robot.num_bodies, NODE_CHANNELS), dtype=np.float64)
    out[:, :, :3] = positions
    out[:, :, 3:] = _time_derivative(positions, motion.fps)
    rotation = quat_wxyz_to_matrix(motion.root_quat_wxyz)  # (T, 3, 3), p_world = R p_body
    out[:, 0, :3] = rotation[:, 2, :]  # R^T e_z
    velocity = _time_derivative(motion.root_pos, motion.fps)  # (T, 3) m/s, world
    psi = heading(rotation)
    c, s = np.cos(psi), np.sin(psi)
    out[:, 0, 3] = c * velocity[:, 0] + s * velocity[:, 1]
    out[:, 0, 4] = -s * velocity[:, 0] + c * velocity[:, 1]
    out[:, 0, 5] = velocity[:, 2]
    return out.astype(np.float32)


def num_windows(frames: int, window: int, hop: int) -> int:
    """``floor((T - W) / hop) + 1`` windows of ``W`` frames every ``hop`` frames; 0 when ``T < W``."""
    if window < 1 or hop < 1:
        raise ValueError(f"windows: window and hop must be >= 1 frame, got window={window}, hop={hop}")
    return 0 if frames < window else (frames - window) // hop + 1


def windows(features: np.ndarray, window: int, hop: int) -> np.ndarray:
    """``(N, window, ...)`` copies of ``features[i*hop : i*hop + window]``, ``N = num_windows(T, window, hop)``.

    ``features`` is ``(T, ...)`` (normally ``(T, 30, 6)``); a clip shorter than ``window`` gives ``N = 0``.
    The dtype is kept.
    """
    features = np.asarray(features)
    count = num_windows(features.shape[0], window, hop)
    if count == 0:
        return np.empty((0, window, *features.shape[1:]), dtype=features.dtype)
    view = np.lib.stride_tricks.sliding_window_view(features, window, axis=0)[::hop]  # (N, ..., window)
    return np.ascontiguousarray(np.moveaxis(view[:count], -1, 1))
