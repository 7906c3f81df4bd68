"""Splitting the required contact wrench between the feet in contact: one small QP per frame.

Each foot ``f`` in contact carries a wrench ``w_f = (f, n)`` (N, N·m) at the centre ``c_f`` of its sole
rectangle (the bounding box of its sole points in the foot frame, half extents ``X``, ``Y``), in foot
axes.  With the foot's world pose ``(R_f, p_f)`` it contributes ``A_f w_f`` to the world wrench about
the origin, ``A_f = [[R_f, 0], [[c_f]x R_f, R_f]]`` (``c_f`` in world).  Constraints, in the foot frame:

    f_z >= 0                                    unilateral
    |f_x|, |f_y| <= mu / sqrt(2) f_z            friction pyramid inscribed in the cone of coefficient mu
    |n_y| <= X f_z,  |n_x| <= Y f_z             centre of pressure inside the sole rectangle
    |n_z| <= mu / sqrt(2) (X + Y) f_z            yaw moment the sole can hold without slipping

The QP minimises ``||A w - W||^2 + eps ||w||^2`` over the stacked ``w`` of the feet in contact, with
``W`` the wrench the motion needs (floating-base part of rnea, world frame, about the origin).  The
feasible set always contains ``w = 0``, so every frame has a solution; when ``W`` is reachable the
residual is ~0 and the tiny ``eps`` picks the minimum-norm split.  The matrices are built for all
frames at once with numpy; the QPs are solved per frame with DAQP (its own interface: qpsolvers'
wrapper costs more than the solve).

The joint torques the foot wrenches take off the hinges, ``J_f^T w_f``, follow from statics
(:func:`contact_joint_torques`): for a hinge between the pelvis and foot ``f`` the moment of the foot's
wrench about the hinge axis.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import daqp
import numpy as np

from beat2g1.robot import G1

#: Regularisation of the split (relative to the unit weight of the wrench residual).
EPSILON = 1e-6


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def foot_constraints(half_x: float, half_y: float, mu: float) -> np.ndarray:
    """``(11, 6)`` matrix ``G`` with ``G w <= 0`` the constraints of one foot's wrench (module docstring)."""
    m = mu / math.sqrt(2.0)
    rows = [[0, 0, -1, 0, 0, 0],
            [1, 0, -m, 0, 0, 0], [-1, 0, -m, 0, 0, 0], [0, 1, -m, 0, 0, 0], [0, -1, -m, 0, 0, 0],
            [0, 0, -half_x, 0, 1, 0], [0, 0, -half_x, 0, -1, 0],
            [0, 0, -half_y, 1, 0, 0], [0, 0, -half_y, -1, 0, 0],
            [0, 0, -m * (half_x + half_y), 0, 0, 1], [0, 0, -m * (half_x + half_y), 0, 0, -1]]
    return np.array(rows, dtype=np.float64)


def wrench_maps(rotation: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """``(T, F, 6, 6)`` maps ``A_f`` of foot wrenches (foot axes, at the sole centre) to world wrenches
    about the origin; ``rotation`` ``(T, F, 3, 3)``, ``centre`` ``(T, F, 3)`` world sole centres."""
    out = np.zeros((*rotation.shape[:2], 6, 6))
    out[..., :3, :3] = rotation
    out[..., 3:, 3:] = rotation
    out[..., 3:, :3] = _skew(centre) @ rotation
    return out


def split_wrenches(required: np.ndarray, maps: np.ndarray, contact: np.ndarray, constraints: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Foot wrenches ``(T, F, 6)`` (zeros for feet not in contact) and the residual ``(T, 6)`` ``A w - W``.

    ``required`` ``(T, 6)`` world wrench about the origin; ``maps`` ``(T, F, 6, 6)``; ``contact``
    ``(T, F)`` bool; ``constraints`` ``(F, C, 6)``, ``G_f w_f <= 0`` per foot.  Frames with a NaN ``required``
    get NaN.  The frames are grouped by their set of feet in contact; per group the Hessians, linear
    terms and the block-diagonal ``G`` are assembled at once, and DAQP solves each frame's QP.
    """
    frames, feet = contact.shape
    wrenches = np.zeros((frames, feet, 6))
    finite = np.isfinite(required).all(axis=1)
    solve = finite & contact.any(axis=1)
    pattern = contact.astype(np.int64) @ (1 << np.arange(feet))               # (T,) bit f: foot f in contact
    for code in np.unique(pattern[solve]):
        on = np.flatnonzero((int(code) >> np.arange(feet)) & 1)
        ts = np.flatnonzero(solve & (pattern == code))
        block = np.swapaxes(maps[ts][:, on], 1, 2).reshape(ts.size, 6, on.size * 6)   # [A_f ...] of the feet on
        hessian = np.ascontiguousarray(np.einsum("tik,til->tkl", block, block) + EPSILON * np.eye(on.size * 6))
        linear = np.ascontiguousarray(-np.einsum("tik,ti->tk", block, required[ts]))
        rows = constraints.shape[1]
        g = np.zeros((on.size * rows, on.size * 6))
        for k, foot in enumerate(on):
            g[k * rows:(k + 1) * rows, k * 6:(k + 1) * 6] = constraints[foot]
        upper, lower = np.zeros(g.shape[0]), np.full(g.shape[0], -1e30)
        sense = np.zeros(g.shape[0], dtype=np.intc)
        for n, t in enumerate(ts):
            solution, _, exitflag, _ = daqp.solve(hessian[n], linear[n], g, upper, lower, sense)
            if exitflag > 0:
                wrenches[t, on] = np.asarray(solution).reshape(on.size, 6)
    wrenches[~finite] = np.nan
    stacked = np.swapaxes(maps, 1, 2).reshape(frames, 6, feet * 6)              # (T, 6, 6F): [A_1 ... A_F]
    residual = np.einsum("tik,tk->ti", stacked, wrenches.reshape(frames, feet * 6)) - required
    return wrenches, residual


@dataclass(frozen=True, eq=False)
class _Chains:
    """Per foot, the hinges between the pelvis and the foot body: their indices in ``q``, the bodies they
    move (indices in ``robot.body_names``) and their anchors / axes in those bodies' frames (the MJCF's)."""

    joints: tuple[np.ndarray, np.ndarray]
    bodies: tuple[np.ndarray, np.ndarray]
    anchors: tuple[np.ndarray, np.ndarray]
    axes: tuple[np.ndarray, np.ndarray]


@functools.cache
def _chains(robot: G1) -> _Chains:
    joints, bodies = [], []
    for foot in robot.foot_bodies:
        chain, body = [], int(foot)
        while body >= 0 and robot.body_joints[body] >= 0:
            chain.append(body)
            body = int(robot.body_parents[body])
        bodies.append(np.array(chain[::-1]))
        joints.append(robot.body_joints[bodies[-1]])
    chains = _Chains(joints=tuple(joints), bodies=tuple(bodies),
                     anchors=tuple(robot.model.jnt_pos[j + 1].copy() for j in joints),
                     axes=tuple(robot.model.jnt_axis[j + 1].copy() for j in joints))
    for array in (*chains.joints, *chains.bodies, *chains.anchors, *chains.axes):
        array.flags.writeable = False  # cached per robot: shared by every call
    return chains


def contact_joint_torques(robot: G1, rotations: np.ndarray, positions: np.ndarray,
                          world_wrench: np.ndarray) -> np.ndarray:
    """``(T, 29)`` joint torques ``J_f^T w_f`` summed over the feet: what the foot wrenches ``world_wrench``
    ``(T, F, 6)`` (world force and moment about the origin) take off each hinge.

    For a hinge ``j`` between the pelvis and foot ``f``, with world anchor ``o_j`` and unit axis ``a_j``
    (``rotations`` / ``positions`` ``(T, B, ...)`` of the bodies from forward kinematics), the
    contribution is the wrench's moment about the joint axis, ``a_j . (N_f - o_j x F_f)`` (N·m): the
    same as pinocchio's ``rnea(q, v, a) - rnea(q, v, a, fext)``, without a second rnea pass.
    """
    chains = _chains(robot)
    out = np.zeros((world_wrench.shape[0], len(robot.joint_names)))
    for f in range(world_wrench.shape[1]):
        rotation = rotations[:, chains.bodies[f]]                                      # (T, J, 3, 3)
        anchor = positions[:, chains.bodies[f]] + np.einsum("tjab,jb->tja", rotation, chains.anchors[f])
        axis = np.einsum("tjab,jb->tja", rotation, chains.axes[f])
        force, moment = world_wrench[:, f, None, :3], world_wrench[:, f, None, 3:]
        out[:, chains.joints[f]] += np.einsum("tja,tja->tj", axis, moment - np.cross(anchor, force))
    return out
