"""Batched forward kinematics of the G1, vectorised over frames.

For body ``b`` with parent ``p``, constant offset ``(t_b, R_b)`` from the MJCF and a hinge of angle
``q_j`` about the principal axis ``a`` of its own frame (MuJoCo's convention, anchor at the body
origin):

    p_b = p_p + R_p t_b                   (metres, world frame)
    R_b = R_p R_b0 Rot_a(q_j)             (body axes as world-frame columns)

The root (pelvis) takes ``root_pos`` and ``root_quat_wxyz`` directly, as MuJoCo's free joint does.

Why it is fast without a per-frame loop: frames are stored last (``(bodies, 3, 3, T)``), so every step
above is a handful of elementwise products on contiguous vectors of frames; only the non-zero entries
of ``t_b`` and ``R_b0`` are multiplied; multiplying by ``Rot_a`` only mixes the two columns ``u, v``
orthogonal to ``a``; and frames are processed in cache-sized chunks.  ``cos q``/``sin q`` come from
the half-angle tangent ``t = tan(q/2)``: ``cos = 2/(1 + t^2) - 1``, ``sin = 2t/(1 + t^2)``, because
numpy's float64 ``tan`` is SIMD-vectorised while ``sin``/``cos`` are not (about 8x slower); the
result agrees with ``sin``/``cos`` to ~1e-16 absolute.

The output (2.9 kB per frame) is bounded by memory bandwidth; for sustained throughput pass the
previous result as ``out`` so its storage is overwritten instead of freshly allocated (page faults of
new memory cost about as much as the kinematics itself).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from beat2g1.arrays import as_frames, as_unit_quaternions
from beat2g1.robot.asset import RobotAssetError
from beat2g1.robot.g1 import G1, NUM_JOINTS, load_g1
from beat2g1.rotations import quat_wxyz_to_matrix

#: Frames per chunk: the per-body working set stays in L2 cache (measured best in perf/fk.py).
CHUNK_FRAMES = 4096


@dataclass(frozen=True)
class BodyPoses:
    """World poses of every body over ``T`` frames.

    The arrays are transposed views of frame-last storage; ``np.ascontiguousarray`` them if a C-ordered
    copy is needed.

    Attributes:
        positions: ``(T, B, 3)`` body origins in metres, world frame (MuJoCo ``xpos``).
        rotations: ``(T, B, 3, 3)`` body orientations (MuJoCo ``xmat``), body axes as columns.
        sole_points: ``(T, 2, N, 3)`` left/right sole points in metres, or ``None`` if not requested.
        body_names: names of the ``B`` bodies, in :attr:`G1.body_names` order.
        asset_sha256: sha256 of the MJCF these poses were computed with.
    """

    positions: np.ndarray
    rotations: np.ndarray
    sole_points: np.ndarray | None
    body_names: tuple[str, ...]
    asset_sha256: str

    def position(self, body: str) -> np.ndarray:
        """``(T, 3)`` world positions of one body."""
        return self.positions[:, self._index(body)]

    def _index(self, body: str) -> int:
        if body not in self.body_names:
            raise ValueError(f"unknown body {body!r}; known: {', '.join(self.body_names)}")
        return self.body_names.index(body)


# Columns (u, v) orthogonal to hinge axis a, in cyclic order, and the same pair reversed, as slices so
# that both columns are updated in one call: Rot_a(q) maps u' = c u + s v, v' = c v - s u.
_MIXED_COLUMNS = {0: (slice(1, 3), slice(2, 0, -1)), 1: (slice(2, None, -2), slice(0, 3, 2)),
                  2: (slice(0, 2), slice(1, None, -1))}


@dataclass(frozen=True)
class _Step:
    body: int
    parent: int
    joint: int
    axis: int
    negative_axis: bool
    offset: np.ndarray  # t_b, (3,)
    rotation_t: np.ndarray | None  # R_b0^T, or None for the identity


class ForwardKinematics:
    """Forward kinematics plan for one robot model; see the module docstring for the math."""

    def __init__(self, robot: G1):
        model = robot.model
        self.robot = robot
        steps = []
        for b in range(1, robot.num_bodies):
            body_id, joint = b + 1, int(robot.body_joints[b])
            jnt = joint + 1
            if model.body_jntnum[body_id] != 1:
                raise RobotAssetError(f"body {robot.body_names[b]!r}: expected exactly one hinge")
            axis = model.jnt_axis[jnt]
            principal = np.flatnonzero(np.abs(axis) > 0.5)
            if principal.size != 1 or not np.allclose(np.abs(axis), np.eye(3)[principal[0]], atol=1e-12):
                raise RobotAssetError(f"joint {robot.joint_names[joint]!r}: axis {axis} is not a principal axis")
            if np.any(model.jnt_pos[jnt] != 0.0):
                raise RobotAssetError(f"joint {robot.joint_names[joint]!r}: hinge anchor is not the body origin")
            quat = model.body_quat[body_id]
            identity = np.array_equal(quat, [1.0, 0.0, 0.0, 0.0])
            steps.append(_Step(
                body=b, parent=int(robot.body_parents[b]), joint=joint, axis=int(principal[0]),
                negative_axis=bool(axis[principal[0]] < 0), offset=model.body_pos[body_id].copy(),
                rotation_t=None if identity else quat_wxyz_to_matrix(quat / np.linalg.norm(quat)).T.copy(),
            ))
        self._steps = tuple(steps)

    @staticmethod
    @functools.cache
    def for_robot(robot: G1) -> ForwardKinematics:
        """The (cached) plan for ``robot``."""
        return ForwardKinematics(robot)

    def __call__(
        self,
        root_pos: np.ndarray,
        root_quat_wxyz: np.ndarray,
        q: np.ndarray,
        sole_points: bool = True,
        out: BodyPoses | None = None,
    ) -> BodyPoses:
        """World pose of every body; see :func:`fk`."""
        root_pos = as_frames("root_pos", root_pos, 3)
        frames = root_pos.shape[0]
        root_quat = as_unit_quaternions("root_quat_wxyz", root_quat_wxyz, frames)
        q_t = np.ascontiguousarray(as_frames("q", q, NUM_JOINTS, frames).T)
        robot = self.robot
        positions, rotations, soles = self._storage(frames, sole_points, out)
        scratch = _Scratch(min(CHUNK_FRAMES, frames))
        for start in range(0, frames, CHUNK_FRAMES):
            chunk = slice(start, min(start + CHUNK_FRAMES, frames))
            self._chunk(root_pos[chunk], root_quat[chunk], q_t[:, chunk], positions[..., chunk],
                        rotations[..., chunk], scratch.view(chunk.stop - chunk.start))
            if soles is not None:
                for foot, body in enumerate(robot.foot_bodies):
                    # (N, 3) @ (3, 3, n) -> (3, N, n): row i of R times each local point.
                    np.matmul(robot.sole_points[foot], rotations[body, ..., chunk], out=soles[foot, ..., chunk])
                    soles[foot, ..., chunk] += positions[body, :, None, chunk]
        return BodyPoses(
            positions=positions.transpose(2, 0, 1),
            rotations=rotations.transpose(3, 0, 1, 2),
            sole_points=None if soles is None else soles.transpose(3, 0, 2, 1),
            body_names=robot.body_names,
            asset_sha256=robot.asset.sha256,
        )

    def _storage(self, frames: int, sole_points: bool, out: BodyPoses | None):
        """Frame-last output arrays: new ones, or the storage behind ``out`` (checked to fit)."""
        nb, ns = self.robot.num_bodies, self.robot.sole_points.shape[1]
        if out is None:
            soles = np.empty((2, 3, ns, frames)) if sole_points else None
            return np.empty((nb, 3, frames)), np.empty((nb, 3, 3, frames)), soles
        storage = (out.positions.transpose(1, 2, 0), out.rotations.transpose(1, 2, 3, 0),
                   None if out.sole_points is None else out.sole_points.transpose(1, 3, 2, 0))
        fits = (storage[0].shape == (nb, 3, frames) and storage[0].flags.c_contiguous
                and storage[1].flags.c_contiguous and (storage[2] is not None) == sole_points
                and (storage[2] is None or storage[2].flags.c_contiguous))
        if not fits:
            raise ValueError(
                f"out: expected a BodyPoses from an earlier call with T = {frames} and "
                f"sole_points={sole_points}, got positions of shape {out.positions.shape}"
            )
        return storage

    def _chunk(self, root_pos, root_quat, q_t, P, R, s: _Scratch) -> None:
        P[0] = root_pos.T
        R[0] = quat_wxyz_to_matrix(root_quat).transpose(1, 2, 0)
        # Half-angle tangent -> cos, sin (see module docstring); sin is stored as (+sin, -sin).
        t = np.multiply(q_t, 0.5, out=s.t)
        np.tan(t, out=t)
        np.multiply(t, t, out=s.cos)
        np.add(s.cos, 1.0, out=s.cos)
        np.divide(2.0, s.cos, out=s.cos)                # 2/(1 + t^2)
        np.multiply(t, s.cos, out=s.sin[:, 0])          # sin = 2t/(1 + t^2)
        np.subtract(s.cos, 1.0, out=s.cos)              # cos = 2/(1 + t^2) - 1
        np.negative(s.sin[:, 0], out=s.sin[:, 1])
        for step in self._steps:
            Rp, Pb, Rb = R[step.parent], P[step.body], R[step.body]
            # p_b = p_p + R_p t_b: row i of R_p (3, n) times t_b.
            np.matmul(step.offset, Rp, out=Pb)
            np.add(Pb, P[step.parent], out=Pb)
            if step.rotation_t is None:
                A = Rp
            else:  # A = R_p R_b0: row i of A is R_b0^T @ (row i of R_p), (3, 3) @ (3, 3, n)
                A = np.matmul(step.rotation_t, Rp, out=s.mat)
            uv, vu = _MIXED_COLUMNS[step.axis]
            sin = s.sin[step.joint, ::-1] if step.negative_axis else s.sin[step.joint]
            Rb[:, step.axis] = A[:, step.axis]
            np.multiply(A[:, uv], s.cos[step.joint], out=Rb[:, uv])
            np.multiply(A[:, vu], sin, out=s.pair)
            np.add(Rb[:, uv], s.pair, out=Rb[:, uv])


class _Scratch:
    """Reusable chunk buffers, so the hot loop allocates nothing."""

    def __init__(self, n: int):
        self._t, self._cos = np.empty((NUM_JOINTS, n)), np.empty((NUM_JOINTS, n))
        self._sin = np.empty((NUM_JOINTS, 2, n))
        self._pair, self._mat = np.empty((3, 2, n)), np.empty((3, 3, n))
        self.view(n)

    def view(self, n: int) -> _Scratch:
        self.t, self.cos, self.sin = self._t[:, :n], self._cos[:, :n], self._sin[..., :n]
        self.pair, self.mat = self._pair[..., :n], self._mat[..., :n]
        return self


def fk(
    root_pos: np.ndarray,
    root_quat_wxyz: np.ndarray,
    q: np.ndarray,
    robot: G1 | None = None,
    sole_points: bool = True,
    out: BodyPoses | None = None,
) -> BodyPoses:
    """World position and rotation of every G1 body, and the sole points, for ``T`` frames.

    Args:
        root_pos: ``(T, 3)`` pelvis position in metres (world, z up).
        root_quat_wxyz: ``(T, 4)`` pelvis orientation, unit quaternions (w, x, y, z).
        q: ``(T, 29)`` joint angles in rad, official order (:data:`beat2g1.robot.JOINT_NAMES`).
        robot: the embodiment (default: :func:`load_g1`).
        sole_points: also compute the ``(T, 2, N, 3)`` sole points.
        out: a result of an earlier call with the same ``T`` and ``sole_points``, whose arrays are
            overwritten (and returned) instead of allocating new ones.

    Raises:
        ValueError: a wrong shape, NaN/inf, or a quaternion that is not unit length.
    """
    return ForwardKinematics.for_robot(robot or load_g1())(root_pos, root_quat_wxyz, q, sole_points, out)
