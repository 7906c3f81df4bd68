"""Clearance between the G1's limbs on the collision model's hulls: the pairs the retargeter protects.

The geometry and the pairs are the robot's collision model (:mod:`beat2g1.robot.collision`), the ones the
self-collision filter checks.  Protected are the checked mesh pairs that a retargeted motion can bring
together: an arm link from the upper arm down (``shoulder_yaw_link`` to the hand) against anything outside its
own arm (its own shoulder links included in the arm), and a left-leg link against a right-leg link.  Each is kept
``margin_m`` apart (signed hull distance, :class:`~beat2g1.robot.collision.HullDistances`), or, for the few pairs
closer than that in the standing pose, half their standing distance.  A pair is resolved by the limbs that make it:
the arm(s) of an arm pair, the two legs of a leg pair; the waist, pelvis and legs do not give way to a hand (a hand
resting on the thigh would otherwise push the pelvis off its target).

A constraint row linearises the distance ``d`` of hulls ``a``, ``b`` with witness points ``w_a``, ``w_b`` and the
unit normal ``n = (w_b - w_a) / d`` (pointing from ``a`` to ``b``, also when they penetrate):
``d + n . (J_b(w_b) - J_a(w_a)) delta >= margin``, with ``J`` the positional Jacobians of the witness points
moving with their bodies.  Pairs are culled first by their bounding spheres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from beat2g1.robot import G1, BodyPoses, fk
from beat2g1.robot.collision import HullDistances, collision_pairs, link_meshes
from beat2g1.robot.jacobians import point_jacobians

#: Arm links from the upper arm down: what reaches the body and the other arm.
ARM_LINKS = ("shoulder_yaw_link", "elbow_link", "wrist_roll_link", "wrist_pitch_link", "wrist_yaw_link")
LEG_LINKS = ("hip_pitch_link", "hip_roll_link", "hip_yaw_link", "knee_link", "ankle_pitch_link", "ankle_roll_link")


def _limb(name: str) -> str:
    """``"left_arm"`` (shoulder to hand), ``"right_leg"``, ... or ``"body"``."""
    side = name.split("_")[0]
    if side in ("left", "right"):
        return f"{side}_{'leg' if name.endswith(LEG_LINKS) else 'arm'}"
    return "body"


@dataclass(frozen=True, eq=False)
class ProtectedPairs:
    """Mesh pairs ``(P, 2)`` (indices into :func:`link_meshes`), their bodies ``(P, 2)``, margins ``(P,)`` (m) and
    the velocity coordinates that resolve each, ``columns (P, nv)`` (1 for the limbs making the pair, else 0)."""

    mesh_pairs: np.ndarray
    bodies: np.ndarray
    margins: np.ndarray
    columns: np.ndarray
    names: tuple[str, ...]


@functools.lru_cache(maxsize=4)
def protected_pairs(robot: G1, margin_m: float) -> ProtectedPairs:
    """The protected pairs (module docstring) and their margins."""
    meshes = link_meshes(robot)
    pairs = collision_pairs(robot)
    # The limb of each hinge: that of the body it moves (velocity coordinate 6 + k for hinge k).
    hinge_limb = np.array([_limb(robot.body_names[int(np.flatnonzero(robot.body_joints == k)[0])])
                           for k in range(len(robot.joint_names))])
    keep, columns = [], []
    for k, (a, b) in enumerate(pairs.mesh_pairs.tolist()):
        na, nb = robot.body_names[meshes[a].body], robot.body_names[meshes[b].body]
        la, lb = _limb(na), _limb(nb)
        distal = na.endswith(ARM_LINKS) or nb.endswith(ARM_LINKS)
        arm = distal and la != lb   # the upper arm down, against the body, the legs or the other arm
        legs = {la, lb} == {"left_leg", "right_leg"}
        if arm or legs:
            keep.append(k)
            movers = {la, lb} if legs else {la, lb} & {"left_arm", "right_arm"}
            columns.append(np.r_[np.zeros(6), np.isin(hinge_limb, sorted(movers))])
    mesh_pairs = pairs.mesh_pairs[keep]
    columns = np.array(columns, dtype=float)
    standing = robot.standing_qpos[None]
    poses = fk(standing[:, :3], standing[:, 3:7], standing[:, 7:], robot, sole_points=False)
    rows = np.zeros(len(mesh_pairs), dtype=int)
    distance, _ = HullDistances(robot).signed(poses.positions[rows], poses.rotations[rows], mesh_pairs)
    margins = np.minimum(margin_m, 0.5 * np.maximum(distance, 0.0))
    bodies = np.array([[meshes[a].body, meshes[b].body] for a, b in mesh_pairs.tolist()], dtype=int)
    names = tuple(f"{meshes[a].name}|{meshes[b].name}" for a, b in mesh_pairs.tolist())
    for array in (mesh_pairs, bodies, margins, columns):
        array.setflags(write=False)
    return ProtectedPairs(mesh_pairs, bodies, margins, columns, names)


@dataclass(frozen=True)
class ClearanceRows:
    """Linearised clearance constraints ``d + normal_jacobian @ delta >= margin`` of ``n`` (frame, pair) rows.

    Attributes:
        frame: ``(n,)`` frame index; pair: ``(n,)`` index into :attr:`ProtectedPairs.mesh_pairs`.
        distance: ``(n,)`` signed hull distance (m); margin: ``(n,)`` its bound (m).
        jacobian: ``(n, nv)`` the distance's gradient ``n . (J_b(w_b) - J_a(w_a))``.
    """

    frame: np.ndarray
    pair: np.ndarray
    distance: np.ndarray
    margin: np.ndarray
    jacobian: np.ndarray


class Clearance:
    """Distances, lower bounds and constraint rows of the protected pairs (module docstring).

    Exact hull distances cost ~6 us a pair, and bounding spheres are loose around these bulky hulls (ten pairs a
    frame within 3 cm by their spheres, half a pair by their hulls, on the real BEAT2 take), so a pair's distance
    is tracked by a conservative *lower bound* instead: a pair measured at distance ``d`` is at least
    ``d - (m_a + m_b)`` apart once its hulls have moved by at most ``m_a``, ``m_b``
    (:meth:`motion`); only pairs whose bound falls within ``margin + activation`` are measured exactly.
    Holds MuJoCo scratch data: one instance per thread.
    """

    def __init__(self, robot: G1, margin_m: float, activation_m: float):
        self.robot = robot
        self.pairs = protected_pairs(robot, margin_m)
        self.activation = float(activation_m)
        self.distances = HullDistances(robot)
        self.watch = self.pairs.margins + self.activation     # (P,) a bound below this is measured exactly
        meshes = link_meshes(robot)
        self._mesh_body = np.array([mesh.body for mesh in meshes])
        d = self.distances
        self._reach = np.linalg.norm(d.sphere_centre, axis=1) + d.sphere_radius   # (M,) farthest hull point (m)

    def sphere_bounds(self, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """``(..., P)`` lower bounds from the bounding spheres, for body ``positions (..., B, 3)`` and ``rotations
        (..., B, 3, 3)``."""
        flat = self.distances.sphere_gaps(positions.reshape(-1, *positions.shape[-2:]),
                                          rotations.reshape(-1, *rotations.shape[-3:]), self.pairs.mesh_pairs)
        return flat.reshape(*positions.shape[:-2], -1)

    def motion(self, positions: np.ndarray, rotations: np.ndarray, moved_positions: np.ndarray,
               moved_rotations: np.ndarray) -> np.ndarray:
        """``(..., P)`` the most any point of either hull of each pair moved, relative to the pelvis (distances do not
        change when both hulls move together), between two sets of body poses: a hull point ``p + R v`` moves by at
        most ``|dp| + |R' - R|_2 |v|``, with ``|v| <= |c| + r`` (its bounding sphere's centre and radius in its body
        frame) and ``|R' - R|_2 = sqrt(3 - tr(R^T R'))`` (``2 sin(theta / 2)``); summed over the pair's two hulls."""
        positions, rotations = _in_pelvis_frame(positions, rotations)
        moved_positions, moved_rotations = _in_pelvis_frame(moved_positions, moved_rotations)
        shift = np.linalg.norm(moved_positions - positions, axis=-1)                           # (..., B)
        turn = np.sqrt(np.maximum(3.0 - np.einsum("...bij,...bij->...b", rotations, moved_rotations), 0.0))
        body = self._mesh_body
        mesh = shift[..., body] + turn[..., body] * self._reach                                 # (..., M)
        pairs = self.pairs.mesh_pairs
        return mesh[..., pairs[:, 0]] + mesh[..., pairs[:, 1]]

    def measure(self, poses: BodyPoses, reference: BodyPoses | None = None, bounds: np.ndarray | None = None,
                slack: float | None = None) -> tuple[ClearanceRows, np.ndarray]:
        """Rows of every (frame, pair) of ``poses`` within ``margin + slack`` (default: the activation distance), and
        every pair's lower bound on every frame ``(T, P)`` (exact where measured).  The bounds are those of
        ``reference`` poses less the motion since (``bounds`` known there), else the bounding spheres'; a pair whose
        bound is within reach is bounded again by its covering spheres, and measured exactly if still within."""
        slack = self.activation if slack is None else slack
        reach = self.pairs.margins + slack
        if bounds is None:
            lower = self.sphere_bounds(poses.positions, poses.rotations)
        else:
            lower = bounds - self.motion(reference.positions, reference.rotations, poses.positions, poses.rotations)
        frame, pair = np.nonzero(lower < reach)
        if frame.size:
            mesh_pairs = self.pairs.mesh_pairs[pair]
            positions, rotations = poses.positions[frame], poses.rotations[frame]
            if bounds is not None:
                lower[frame, pair] = np.maximum(lower[frame, pair], self.distances.sphere_gaps(
                    positions, rotations, mesh_pairs, rowwise=True))
            lower[frame, pair] = np.maximum(lower[frame, pair],
                                            self.distances.cover_gaps(positions, rotations, mesh_pairs))
            frame, pair = np.nonzero(lower < reach)
        distance, witness = self.distances.signed(poses.positions[frame], poses.rotations[frame],
                                                  self.pairs.mesh_pairs[pair])
        lower[frame, pair] = distance
        near = distance < reach[pair]
        return self._rows(poses, frame[near], pair[near], distance[near], witness[near]), lower

    def rows(self, poses: BodyPoses, frame: np.ndarray, pair: np.ndarray) -> ClearanceRows:
        """Exact distances and linearised rows of the ``(frame, pair)`` candidates at ``poses`` (the clip's)."""
        distance, witness = self.distances.signed(poses.positions[frame], poses.rotations[frame],
                                                  self.pairs.mesh_pairs[pair])
        return self._rows(poses, frame, pair, distance, witness)

    def _rows(self, poses: BodyPoses, frame: np.ndarray, pair: np.ndarray, distance: np.ndarray,
              witness: np.ndarray) -> ClearanceRows:
        rows = BodyPoses(poses.positions[frame], poses.rotations[frame], None, poses.body_names, poses.asset_sha256)
        jac = point_jacobians(self.robot, rows, self.pairs.bodies[pair], witness)      # (n, 2, 3, nv)
        jacobian = np.einsum("ni,nij->nj", _normals(witness, distance), jac[:, 1] - jac[:, 0])
        return ClearanceRows(frame, pair, distance, self.pairs.margins[pair], jacobian * self.pairs.columns[pair])

    def frame_rows(self, model: mujoco.MjModel, data: mujoco.MjData, pair: np.ndarray) -> ClearanceRows:
        """Exact rows of ``pair`` at one MuJoCo state (``data`` after ``mj_kinematics``/``mj_comPos``; ``model``
        must have the collision model's :func:`~beat2g1.robot.collision.hull_model` geoms)."""
        count = len(pair)
        distance, witness = np.empty(count), np.empty((count, 6))
        jacobian = np.zeros((count, model.nv))
        if not count:
            return ClearanceRows(np.zeros(0, dtype=int), pair, distance, self.pairs.margins[pair], jacobian)
        geoms = self.distances.mesh_geom[self.pairs.mesh_pairs[pair]].tolist()
        bodies = (self.pairs.bodies[pair] + 1).tolist()
        jac = np.empty((count, 2, 3, model.nv))
        for k, ((g1, g2), (b1, b2)) in enumerate(zip(geoms, bodies, strict=True)):
            distance[k] = mujoco.mj_geomDistance(model, data, g1, g2, 1.0, witness[k])
            mujoco.mj_jac(model, data, jac[k, 0], None, witness[k, :3], b1)
            mujoco.mj_jac(model, data, jac[k, 1], None, witness[k, 3:], b2)
        normal = _normals(witness.reshape(count, 2, 3), distance)
        jacobian = np.einsum("ni,nij->nj", normal, jac[:, 1] - jac[:, 0]) * self.pairs.columns[pair]
        return ClearanceRows(np.zeros(count, dtype=int), pair, distance, self.pairs.margins[pair], jacobian)


def _in_pelvis_frame(positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body poses ``(..., B, 3)``, ``(..., B, 3, 3)`` relative to body 0 (the pelvis)."""
    pelvis_t = np.swapaxes(rotations[..., :1, :, :], -1, -2)
    return (np.einsum("...bij,...bj->...bi", pelvis_t, positions - positions[..., :1, :]), pelvis_t @ rotations)


def _normals(witness: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Unit normals ``(n, 3)`` from hull ``a`` to ``b``: ``(w_b - w_a) / d`` (the sign of ``d`` flips it when the
    hulls penetrate); pairs exactly touching (``d = 0``) fall back to the direction between the witness points."""
    gap = witness[:, 1] - witness[:, 0]
    length = np.linalg.norm(gap, axis=1)
    sign = np.where(distance < 0.0, -1.0, 1.0)
    return sign[:, None] * gap / np.maximum(length, 1e-12)[:, None]

