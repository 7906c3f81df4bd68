"""Velocities and accelerations of a G1 clip: local Savitzky–Golay differences on the configuration manifold.

For frame ``t`` every frame ``u`` of its window is expressed in the tangent space at ``q_t``:

* joints: ``y_u = q_u - q_t`` (rad);
* base translation in the base frame of ``t``: ``y_u = R_t^T (p_u - p_t)`` (m);
* base rotation: ``r_u = log(R_t^T R_u)`` (rotation vector, rad).

A polynomial of order ``order`` is least-squares fitted to ``y`` over a window of ``window`` frames
(centred on ``t``; at the clip edges the first / last full window, evaluated off-centre, so no edge
frame is NaN) and differentiated at ``t``: Savitzky–Golay smoothing followed by the first and second
difference, ``dt = 1 / fps``.  In exponential coordinates the first two derivatives at ``t`` are the
body-frame angular velocity ``omega`` and its derivative ``omega_dot``; the base's spatial velocity
and acceleration in pinocchio's free-flyer convention (local frame, linear part first) are then

    v_base = (R_t^T p_dot, omega),    a_base = (R_t^T p_ddot - omega x R_t^T p_dot, omega_dot).

Velocity layout ``(T, 35)``: base linear (3), base angular (3), 29 joints (official order).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.signal import savgol_coeffs

from beat2g1.rotations import quat_wxyz_to_matrix


@functools.cache
def savgol_coefficients(window: int, order: int) -> np.ndarray:
    """``(3, window, window)``: ``C[d, e, j]`` weights frame ``j`` of a window for the ``d``-th derivative
    (per frame^d) at window position ``e`` of the least-squares polynomial of degree ``order``
    (:func:`scipy.signal.savgol_coeffs`; derivatives above ``order`` are 0)."""
    out = np.zeros((3, window, window))
    for d in range(min(order, 2) + 1):
        for e in range(window):
            out[d, e] = savgol_coeffs(window, order, deriv=d, pos=e, use="dot")
    return out


def cutoff_hz(window: int, order: int, fps: float) -> float:
    """-3 dB frequency (Hz) of the centred Savitzky–Golay smoother (the filter in front of the differences)."""
    weights = savgol_coefficients(window, order)[0, window // 2]
    freqs = np.linspace(0.0, fps / 2.0, 2001)
    response = np.abs(np.exp(-2j * np.pi * np.outer(freqs / fps, np.arange(window))) @ weights)
    return float(freqs[np.argmax(response < 1.0 / math.sqrt(2.0))]) if (response < 1 / math.sqrt(2)).any() \
        else fps / 2.0


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    return np.concatenate([aw * bw - np.sum(av * bv, axis=-1, keepdims=True),
                           aw * bv + bw * av + np.cross(av, bv)], axis=-1)


def _quat_log(quat: np.ndarray) -> np.ndarray:
    """Rotation vectors of unit quaternions (w, x, y, z), angle in [0, pi]."""
    quat = np.where(quat[..., :1] < 0.0, -quat, quat)
    vec = quat[..., 1:]
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(norm, quat[..., :1])
    scale = np.where(norm > 1e-12, angle / np.maximum(norm, 1e-300), 2.0)
    return vec * scale


def tangent_derivatives(root_pos: np.ndarray, root_quat_wxyz: np.ndarray, q: np.ndarray, fps: float,
                        window: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """``(v, a)``, each ``(T, 35)``: velocity and acceleration of every frame (module docstring).

    The window shrinks to the clip for clips shorter than ``window`` (order to at most ``T - 1``); a
    single frame has zero velocity and acceleration.
    """
    frames = q.shape[0]
    window = min(window, frames)
    order = min(order, window - 1)
    velocity = np.zeros((frames, 6 + q.shape[1]))
    acceleration = np.zeros_like(velocity)
    if frames < 2:
        return velocity, acceleration
    half = window // 2
    start = np.clip(np.arange(frames) - half, 0, frames - window)   # (T,) first frame of each window
    position = np.arange(frames) - start                             # (T,) where t sits in its window
    index = start[None, :] + np.arange(window)[:, None]              # (W, T): window axis first, so the
    coef = np.swapaxes(savgol_coefficients(window, order)[:, position], 1, 2)   # sums below run over
    dt = 1.0 / fps                                                   # whole (T, 35) arrays; (3, W, T)

    rotation = quat_wxyz_to_matrix(root_quat_wxyz)                  # (T, 3, 3)
    conj = root_quat_wxyz * np.array([1.0, -1.0, -1.0, -1.0])
    rotvec = _quat_log(_quat_mul(conj[None], root_quat_wxyz[index]))                        # (W, T, 3)
    offset = root_pos[index] - root_pos[None]                                               # (W, T, 3)
    local = sum(offset[..., j, None] * rotation[None, :, j, :] for j in range(3))           # R_t^T offset
    joints = q[index] - q[None]                                                             # (W, T, 29)
    stacked = np.concatenate([local, rotvec, joints], axis=2)                               # (W, T, 35)
    first = (coef[1][..., None] * stacked).sum(axis=0) / dt
    second = (coef[2][..., None] * stacked).sum(axis=0) / dt**2 if order >= 2 else np.zeros_like(first)
    velocity[:] = first
    acceleration[:] = second
    acceleration[:, :3] -= np.cross(first[:, 3:6], first[:, :3])
    return velocity, acceleration
