"""Point and body Jacobians of the G1, vectorised over frames, in MuJoCo's tangent space.

The tangent (``nv = 35``) is MuJoCo's ``qvel`` layout: the free joint's linear velocity in the world frame
(3), its angular velocity in the pelvis frame (3), then the 29 hinge rates.  For a point ``x`` fixed to body
``b`` (world positions, metres):

* base linear columns: ``dx = I``, ``dw = 0``;
* base angular column ``i``: ``dw = R_pelvis e_i``, ``dx = (R_pelvis e_i) x (x - p_pelvis)``;
* hinge ``j`` on body ``c`` (an ancestor of ``b``, or ``b``): axis ``a_j = s_j R_c e_{k_j}`` (world; the
  hinge's principal axis ``k_j`` and sign ``s_j`` in its body frame), anchor ``p_c`` (the G1's hinges sit at
  their body origins), ``dw = a_j``, ``dx = a_j x (x - p_c)``; other hinges give zero columns.

These are MuJoCo's ``mj_jac``/``mj_jacBody`` (tested to 1e-12), computed for all frames at once from
:func:`beat2g1.robot.fk`'s poses instead of one ``mj_kinematics`` + ``mj_comPos`` per frame.
"""

from __future__ import annotations

import functools

import numpy as np

from beat2g1.robot.g1 import G1, NUM_JOINTS
from beat2g1.robot.kinematics import BodyPoses

NV = 6 + NUM_JOINTS


@functools.cache
def _structure(robot: G1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ancestors (B, 29) bool, joint body (29,), signed axis (29, 3))``."""
    model = robot.model
    bodies = robot.num_bodies
    joint_body = np.empty(NUM_JOINTS, dtype=int)
    for b in range(bodies):
        if robot.body_joints[b] >= 0:
            joint_body[robot.body_joints[b]] = b
    ancestors = np.zeros((bodies, NUM_JOINTS), dtype=bool)
    for b in range(bodies):
        c = b
        while c > 0:
            ancestors[b, robot.body_joints[c]] = True
            c = robot.body_parents[c]
    axis = model.jnt_axis[1:].copy()
    for array in (ancestors, joint_body, axis):
        array.setflags(write=False)
    return ancestors, joint_body, axis


def joint_axes(robot: G1, poses: BodyPoses) -> tuple[np.ndarray, np.ndarray]:
    """``(axes (T, 29, 3), anchors (T, 29, 3))``: world hinge axes and anchors (MuJoCo ``xaxis``, ``xanchor``)."""
    _, joint_body, axis = _structure(robot)
    rotations = poses.rotations[:, joint_body]                      # (T, 29, 3, 3)
    return np.einsum("tjik,jk->tji", rotations, axis), poses.positions[:, joint_body]


def point_jacobians(robot: G1, poses: BodyPoses, bodies: np.ndarray, points: np.ndarray,
                    axes: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``(T, P, 3, nv)`` positional Jacobians of world points ``points (T, P, 3)`` fixed to ``bodies``: ``(P,)``
    body indices (the same on every frame) or ``(T, P)`` (one per frame and point).

    ``axes`` is :func:`joint_axes` of ``poses`` when the caller already has it.
    """
    ancestors, _, _ = _structure(robot)
    hinge_axis, anchor = joint_axes(robot, poses) if axes is None else axes
    frames, count = points.shape[:2]
    out = np.zeros((frames, count, 3, NV))
    out[:, :, [0, 1, 2], [0, 1, 2]] = 1.0
    pelvis_rot, pelvis = poses.rotations[:, 0], poses.positions[:, 0]
    lever = points - pelvis[:, None]                                 # (T, P, 3)
    # (R e_i) x r for each base axis i: columns of R crossed with the lever, as (T, P, 3, 3) [component, i].
    out[..., 3:6] = _cross(np.swapaxes(pelvis_rot, -1, -2)[:, None], lever[:, :, None]).swapaxes(-1, -2)
    mask = ancestors[np.asarray(bodies)]                             # (P, 29) or (T, P, 29)
    arms = points[:, :, None] - anchor[:, None]                      # (T, P, 29, 3)
    cross = _cross(hinge_axis[:, None], arms) * (mask if mask.ndim == 3 else mask[None])[..., None]
    out[..., 6:] = np.swapaxes(cross, -1, -2)
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis, broadcast (``np.cross`` costs several times more on small trailing axes)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def body_jacobians(robot: G1, poses: BodyPoses, bodies: np.ndarray,
                   axes: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(jac_pos (T, K, 3, nv), jac_rot (T, K, 3, nv))`` of body origins ``bodies (K,)`` (``mj_jacBody``)."""
    ancestors, _, _ = _structure(robot)
    axes = joint_axes(robot, poses) if axes is None else axes
    bodies = np.asarray(bodies)
    jac_pos = point_jacobians(robot, poses, bodies, poses.positions[:, bodies], axes)
    jac_rot = np.zeros_like(jac_pos)
    jac_rot[..., 3:6] = poses.rotations[:, None, 0]
    jac_rot[..., 6:] = np.swapaxes(axes[0][:, None] * ancestors[bodies][None, :, :, None], -1, -2)
    return jac_pos, jac_rot


def centre_of_mass(robot: G1, poses: BodyPoses) -> np.ndarray:
    """``(T, 3)`` the whole robot's centre of mass (m, world): ``c = sum_b m_b (p_b + R_b i_b) / M`` with body masses
    ``m_b`` and inertial-frame offsets ``i_b`` of the MJCF (MuJoCo ``body_mass``, ``body_ipos``; ``subtree_com`` of
    the root)."""
    masses, offsets = robot.model.body_mass[1:], robot.model.body_ipos[1:]
    points = poses.positions + np.einsum("tbij,bj->tbi", poses.rotations, offsets)
    return np.einsum("b,tbi->ti", masses, points) / masses.sum()


def com_jacobians(robot: G1, poses: BodyPoses, axes: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(com (T, 3), jacobian (T, 3, nv))``: the centre of mass (:func:`centre_of_mass`) and its Jacobian in the
    tangent space (MuJoCo ``mj_jacSubtreeCom`` of the root).

    Hinge ``j`` moves the subtree below it rigidly about its axis ``a_j`` through ``p_j``, so with that subtree's
    mass ``M_j`` and mass moment ``S_j = sum_{b below j} m_b x_b``, ``dc/dq_j = a_j x (S_j - M_j p_j) / M``; the base
    columns are those of :func:`point_jacobians` at ``c`` (the whole body is the root's subtree).
    """
    ancestors, _, _ = _structure(robot)
    hinge_axis, anchor = joint_axes(robot, poses) if axes is None else axes
    masses, offsets = robot.model.body_mass[1:], robot.model.body_ipos[1:]
    total = masses.sum()
    points = poses.positions + np.einsum("tbij,bj->tbi", poses.rotations, offsets)       # (T, B, 3)
    com = np.einsum("b,tbi->ti", masses, points) / total
    below = ancestors * masses[:, None]                                                   # (B, 29): m_b if b below j
    moment = np.einsum("bj,tbi->tji", below, points)                                      # (T, 29, 3): S_j
    jacobian = np.zeros((len(com), 3, NV))
    jacobian[:, [0, 1, 2], [0, 1, 2]] = 1.0
    lever = com - poses.positions[:, 0]
    jacobian[:, :, 3:6] = _cross(np.swapaxes(poses.rotations[:, 0], -1, -2), lever[:, None]).swapaxes(-1, -2)
    arms = moment - below.sum(axis=0)[None, :, None] * anchor                              # S_j - M_j p_j
    jacobian[:, :, 6:] = np.swapaxes(_cross(hinge_axis, arms), -1, -2) / total
    return com, jacobian
