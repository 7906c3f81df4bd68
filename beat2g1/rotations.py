"""Rotation conventions used throughout beat2g1.

* Quaternions are ``(w, x, y, z)`` (MuJoCo's order; pinocchio and scipy default to xyzw).
* Matrices act on column vectors: ``p_world = R @ p_body``; the columns of ``R`` are the body axes
  expressed in the world frame.
* The 6-D rotation representation (Zhou et al., CVPR 2019) is the first two *columns* of ``R``,
  ``[R[:, 0], R[:, 1]]`` = ``(R00, R10, R20, R01, R11, R21)``; it is mapped back with Gram-Schmidt.
* Heading (yaw) is the angle of the body x-axis projected on the ground plane,
  ``atan2(R10, R00)``, in radians about +z.
"""

from __future__ import annotations

import numpy as np


def quat_wxyz_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` wxyz -> rotation matrices ``(..., 3, 3)``.

    Uses ``R = I + 2 w [v]x + 2 [v]x^2`` written out; the input must already be unit length.
    """
    w, x, y, z = np.moveaxis(quat, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    matrix = np.empty((*quat.shape[:-1], 3, 3))
    matrix[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    matrix[..., 0, 1] = 2.0 * (xy - wz)
    matrix[..., 0, 2] = 2.0 * (xz + wy)
    matrix[..., 1, 0] = 2.0 * (xy + wz)
    matrix[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    matrix[..., 1, 2] = 2.0 * (yz - wx)
    matrix[..., 2, 0] = 2.0 * (xz - wy)
    matrix[..., 2, 1] = 2.0 * (yz + wx)
    matrix[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return matrix


def matrix_to_quat_wxyz(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` wxyz with ``w >= 0``.

    Shepperd's method: of ``4w^2 = 1 + tr R``, ``4x^2 = 1 + R00 - R11 - R22``, ... the largest gives one
    component, the off-diagonal sums and differences the others (no division by a small number); normalised.
    """
    m = np.asarray(matrix, dtype=np.float64).reshape(-1, 3, 3)
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    squares = np.stack([1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22,
                        1.0 - m00 - m11 + m22], axis=1)                      # 4 w^2, 4 x^2, 4 y^2, 4 z^2
    # Row k: 4 q_k times the quaternion (w, x, y, z), from the k-th case.
    scaled = np.stack([
        np.stack([squares[:, 0], m21 - m12, m02 - m20, m10 - m01], axis=1),
        np.stack([m21 - m12, squares[:, 1], m01 + m10, m02 + m20], axis=1),
        np.stack([m02 - m20, m01 + m10, squares[:, 2], m12 + m21], axis=1),
        np.stack([m10 - m01, m02 + m20, m12 + m21, squares[:, 3]], axis=1)], axis=1)
    best = np.argmax(squares, axis=1)
    quat = scaled[np.arange(len(m)), best]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat *= np.where(quat[:, :1] < 0.0, -1.0, 1.0)
    return quat.reshape(*np.shape(matrix)[:-2], 4)


def matrix_to_rot6d(matrix: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` -> ``(..., 6)``: first column then second column of each matrix."""
    return np.concatenate([matrix[..., :, 0], matrix[..., :, 1]], axis=-1)


def rot6d_to_matrix(rot6d: np.ndarray) -> np.ndarray:
    """``(..., 6)`` -> ``(..., 3, 3)`` by Gram-Schmidt on the two stored columns.

    ``b1 = a1/|a1|``, ``b2 = (a2 - (b1.a2) b1)/|...|``, ``b3 = b1 x b2``; exact inverse of
    :func:`matrix_to_rot6d` on rotation matrices, and the nearest-frame projection otherwise.

    Raises:
        ValueError: a column is (nearly) zero or the two columns are (nearly) parallel.
    """
    a1, a2 = rot6d[..., 0:3], rot6d[..., 3:6]
    n1 = np.linalg.norm(a1, axis=-1, keepdims=True)
    b1 = a1 / np.where(n1 > 0, n1, 1.0)
    a2_perp = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    n2 = np.linalg.norm(a2_perp, axis=-1, keepdims=True)
    if np.any(n1 < 1e-8) or np.any(n2 < 1e-8):
        raise ValueError("rot6d: degenerate 6-D rotation (zero or parallel columns); cannot orthonormalise")
    b2 = a2_perp / n2
    return np.stack([b1, b2, np.cross(b1, b2)], axis=-1)


#: Below this quaternion vector norm the rotation vector is 0 (float64's epsilon: mink's ``get_epsilon``).
LOG_EPSILON = float(np.finfo(np.float64).eps)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a b`` of wxyz quaternions ``(..., 4)``."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion) of wxyz quaternions ``(..., 4)``."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def so3_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``(..., 3)`` of unit wxyz quaternions ``(..., 4)``: ``2 atan2(|v|, w) v / |v|``, ``w >= 0``."""
    q = q * np.where(q[..., :1] < 0.0, -1.0, 1.0)
    v = q[..., 1:]
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    safe = np.where(norm < LOG_EPSILON, 1.0, norm)
    return np.where(norm < LOG_EPSILON, 0.0, 2.0 * np.arctan2(norm, q[..., :1]) * v / safe)


def heading(matrix: np.ndarray) -> np.ndarray:
    """Yaw ``atan2(R10, R00)`` in radians, ``(..., 3, 3)`` -> ``(...)``.

    Undefined only when the body x-axis is vertical, which a standing robot base never is.
    """
    return np.arctan2(matrix[..., 1, 0], matrix[..., 0, 0])


def rotation_z(angle: np.ndarray) -> np.ndarray:
    """Rotations about +z by ``angle`` radians, ``(...)`` -> ``(..., 3, 3)``."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    matrix = np.zeros((*angle.shape, 3, 3))
    matrix[..., 0, 0], matrix[..., 0, 1] = c, -s
    matrix[..., 1, 0], matrix[..., 1, 1] = s, c
    matrix[..., 2, 2] = 1.0
    return matrix


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Map angles (rad) to ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
