"""Capsule distances between robot collision geoms over a trajectory, vectorised over frames."""

from __future__ import annotations

import mujoco
import numpy as np

from beat2g1.robot import G1, BodyPoses
from beat2g1.rotations import quat_wxyz_to_matrix


def capsule_segments(robot: G1, poses: BodyPoses, geom: str) -> tuple[np.ndarray, np.ndarray, float]:
    """World end points ``(T, 3)`` x 2 of a capsule's (or sphere's) centre segment, and its radius (m)."""
    model = robot.model
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    if g < 0:
        raise ValueError(f"unknown G1 collision geom {geom!r}")
    kind = int(model.geom_type[g])
    if kind not in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_SPHERE)):
        raise ValueError(f"geom {geom!r} is not a capsule or sphere")
    body = int(model.geom_bodyid[g]) - 1
    half = model.geom_size[g, 1] if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE) else 0.0
    axis = quat_wxyz_to_matrix(model.geom_quat[g])[:, 2] * half
    R, p = poses.rotations[:, body], poses.positions[:, body]
    ends = [p + R @ (model.geom_pos[g] + sign * axis) for sign in (1.0, -1.0)]
    return ends[0], ends[1], float(model.geom_size[g, 0])


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Closest distance between segments ``p1q1`` and ``p2q2`` per row (Ericson, *Real-Time Collision
    Detection*, 5.1.9), degenerate segments (points) included."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = np.einsum("ij,ij->i", d1, d1), np.einsum("ij,ij->i", d2, d2)
    b, c, f = np.einsum("ij,ij->i", d1, d2), np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    tiny = 1e-12
    denom = a * e - b * b
    s = np.where(denom > tiny, np.clip((b * f - c * e) / np.where(denom > tiny, denom, 1.0), 0.0, 1.0), 0.0)
    s = np.where(a > tiny, s, 0.0)
    t = np.where(e > tiny, (b * s + f) / np.where(e > tiny, e, 1.0), 0.0)
    low, high = t < 0.0, t > 1.0
    t = np.clip(t, 0.0, 1.0)
    safe_a = np.where(a > tiny, a, 1.0)
    s = np.where(low & (a > tiny), np.clip(-c / safe_a, 0.0, 1.0), s)
    s = np.where(high & (a > tiny), np.clip((b - c) / safe_a, 0.0, 1.0), s)
    return np.linalg.norm(p1 + d1 * s[:, None] - (p2 + d2 * t[:, None]), axis=1)


def capsule_clearance(robot: G1, poses: BodyPoses, moving: tuple[str, ...], obstacles: tuple[str, ...]) -> np.ndarray:
    """``(T,)`` smallest surface distance (m) between any ``moving`` and ``obstacles`` capsule; < 0 penetrates."""
    best = np.full(poses.positions.shape[0], np.inf)
    segments = {name: capsule_segments(robot, poses, name) for name in (*moving, *obstacles)}
    for m in moving:
        p1, q1, r1 = segments[m]
        for o in obstacles:
            p2, q2, r2 = segments[o]
            best = np.minimum(best, segment_distance(p1, q1, p2, q2) - r1 - r2)
    return best
