"""SE(3) frame-task residuals and their Jacobians, vectorised over any leading axes (frames, tasks).

The same quantities as mink's ``FrameTask`` (mink 1.3, ``tasks/frame_task.py`` and ``lie/se3.py``), so the
lean per-frame step and the whole-clip refinement minimise mink's own objective:

* error ``e = log(T_b^{-1} T_t)`` in ``se(3)``, ``[v; w]`` (translation first), the body twist from the
  current frame ``b`` to its target ``t`` in ``b``'s own axes: with ``R = R_b^T R_t``, ``p = R_b^T (p_t - p_b)``,
  ``w = log(R)`` and ``v = V(w)^{-1} p``,
  ``V^{-1} = I - [w]/2 + (1 - (theta/2) cot(theta/2)) / theta^2 [w]^2``;
* Jacobian ``de/dq = -Jl^{-1}(e) J_b`` with ``J_b = [R_b^T J_pos; R_b^T J_rot]`` the body-frame Jacobian of
  the frame (MuJoCo's world-aligned Jacobians rotated into the frame) and ``Jl^{-1}`` SE(3)'s left-Jacobian
  inverse (Sola et al., "A micro Lie theory", eq. 179b).

Quaternions are wxyz; the rotation log goes through the relative quaternion like mink's (sign made
``w >= 0``), so both agree to round-off.  Small angles use the series that mink uses.
"""

from __future__ import annotations

import numpy as np

from beat2g1.rotations import quat_conjugate, quat_multiply, so3_log

#: Below this squared angle (rad^2) the series forms are used (mink's ``get_epsilon`` of float64).
SMALL = float(np.finfo(np.float64).eps)


def skew(w: np.ndarray) -> np.ndarray:
    """``(..., 3) -> (..., 3, 3)`` cross-product matrices ``[w]``."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def frame_error(frame_quat: np.ndarray, frame_pos: np.ndarray, target_quat: np.ndarray,
                target_pos: np.ndarray, frame_rot: np.ndarray) -> np.ndarray:
    """``(..., 6)`` mink's frame-task error ``log(T_b^{-1} T_t)`` (module docstring).

    ``frame_rot`` is ``R_b`` ``(..., 3, 3)`` (the same rotation as ``frame_quat``), used for the translation.
    """
    w = so3_log(quat_multiply(quat_conjugate(frame_quat), target_quat))
    p = np.einsum("...ji,...j->...i", frame_rot, target_pos - frame_pos)
    theta2 = np.einsum("...i,...i->...", w, w)[..., None]
    theta = np.sqrt(theta2)
    half = 0.5 * theta
    big = theta2 >= SMALL
    coefficient = np.where(big, (1.0 - half * np.cos(half) / np.where(big, np.sin(half), 1.0))
                           / np.where(big, theta2, 1.0), 1.0 / 12.0)
    wxp = np.cross(w, p)
    v = p - 0.5 * wxp + coefficient * np.cross(w, wxp)
    return np.concatenate([v, w], axis=-1)


def _so3_ljacinv(w: np.ndarray, theta2: np.ndarray) -> np.ndarray:
    """SO(3) left-Jacobian inverse ``I - [w]/2 + beta [w]^2`` (mink ``SO3.ljacinv``)."""
    theta = np.sqrt(theta2)
    big = theta >= SMALL
    t2 = np.where(big, theta2, 1.0)
    beta = np.where(big, (1.0 - theta * np.sin(theta) / (2.0 * np.where(big, 1.0 - np.cos(theta), 1.0))) / t2,
                    (1.0 / 12.0) * (1.0 + theta2 / 60.0 * (1.0 + theta2 / 42.0 * (1.0 + theta2 / 40.0))))
    W = skew(w)
    return np.eye(3) - 0.5 * W + beta[..., None, None] * (W @ W)


def _q_matrix(xi: np.ndarray, theta2: np.ndarray) -> np.ndarray:
    """The coupling block ``Q(xi)`` of SE(3)'s left Jacobian (mink ``_getQ``; Sola eq. 180)."""
    theta = np.sqrt(theta2)
    big = theta2 >= SMALL
    t2, t = np.where(big, theta2, 1.0), np.where(big, theta, 1.0)
    t4 = t2 * t2
    s, c = np.sin(theta), np.cos(theta)
    B = np.where(big, (theta - s) / (t2 * t), 1.0 / 6.0 + theta2 / 120.0)
    C = np.where(big, (1.0 - 0.5 * theta2 - c) / t4, -1.0 / 24.0 + theta2 / 720.0)
    D = np.where(big, (2.0 * theta - 3.0 * s + theta * c) / (2.0 * t4 * t), -1.0 / 60.0)
    V, W = skew(xi[..., :3]), skew(xi[..., 3:])
    VW = V @ W
    WV = np.swapaxes(VW, -1, -2)
    WVW = WV @ W
    VWW = VW @ W
    b, c_, d = B[..., None, None], C[..., None, None], D[..., None, None]
    return (0.5 * V + b * (WV + VW + WVW) - c_ * (VWW - np.swapaxes(VWW, -1, -2) - 3.0 * WVW)
            + d * (WVW @ W + W @ WVW))


def se3_ljacinv(xi: np.ndarray) -> np.ndarray:
    """``(..., 6, 6)`` SE(3) left-Jacobian inverse of twists ``xi = [v; w]`` (mink ``SE3.ljacinv``):
    ``[[Jl^-1, -Jl^-1 Q Jl^-1], [0, Jl^-1]]``; the identity where ``|w|^2`` is below :data:`SMALL`."""
    w = xi[..., 3:]
    theta2 = np.einsum("...i,...i->...", w, w)
    out = np.zeros((*xi.shape[:-1], 6, 6))
    with np.errstate(divide="ignore", invalid="ignore"):  # rows below SMALL are replaced by the identity
        inverse = _so3_ljacinv(w, theta2)
        out[..., :3, 3:] = -inverse @ _q_matrix(xi, theta2) @ inverse
    out[..., :3, :3] = inverse
    out[..., 3:, 3:] = inverse
    tiny = theta2 < SMALL
    if np.any(tiny):
        out[tiny] = np.eye(6)
    return out


def frame_jacobian(error: np.ndarray, frame_rot: np.ndarray, jac_pos: np.ndarray, jac_rot: np.ndarray) -> np.ndarray:
    """``(..., 6, nv)`` Jacobian of :func:`frame_error` w.r.t. the tangent displacement: ``-Jl^{-1}(e) J_b``.

    ``jac_pos``, ``jac_rot`` ``(..., 3, nv)`` are MuJoCo's world-aligned Jacobians of the frame (``mj_jacBody``).
    """
    rt = np.swapaxes(frame_rot, -1, -2)
    body = np.concatenate([rt @ jac_pos, rt @ jac_rot], axis=-2)
    return -se3_ljacinv(error) @ body
