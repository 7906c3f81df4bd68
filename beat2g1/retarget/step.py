"""A lean per-frame IK step: mink's QP, assembled into preallocated arrays and solved by DAQP directly.

For frame tasks ``k`` (mink ``FrameTask``: cost vector ``c_k (6,)``, LM damping ``l``), a posture task
(mink ``PostureTask``: cost ``c_p (nv,)``) and held tasks ``h`` (mink's equality ``constraints=``), the step
``d`` (tangent displacement, MuJoCo's ``qvel`` layout) solves mink's QP

    min_d  1/2 sum_k |c_k (J_k d + e_k)|^2 + 1/2 |c_p (J_p d + e_p)|^2 + 1/2 (damping + mu) |d|^2
    s.t.   J_h d = -e_h                                   (held tasks)
           max(-g (q - q_min), -v dt) <= d_j <= min(g (q_max - q), v dt)     (joints j)
           G d <= h                                       (extra rows: floor, clearance)

with ``e_k``, ``J_k`` mink's frame-task error and Jacobian (:mod:`beat2g1.retarget.se3`), ``e_p = q - q*`` on
the joints, ``mu = l sum_k |c_k e_k|^2`` (each frame task's Levenberg-Marquardt term), ``g`` the
``ConfigurationLimit`` gain and ``v`` the ``VelocityLimit`` rates.  mink (``solve_ik`` with
``ConfigurationLimit`` and ``VelocityLimit`` as two row blocks) and this step solve the same QP; the joint
limits here are DAQP's simple bounds (their intersection), and the test checks the two steps agree to 1e-9.
What is saved is mink's per-task Python: every task's residual and Jacobian come from one vectorised pass over
MuJoCo's data (``mj_jacBody`` into preallocated arrays), and the QP goes to ``daqp.solve`` without qpsolvers.
Most steps of smooth motion touch no bound: the equality-constrained minimiser (one LAPACK solve of the KKT
system) is tried first, and it *is* the strictly convex QP's solution when it meets every bound and row; DAQP
solves the steps where it does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import mujoco
import numpy as np
from scipy.linalg.lapack import dgesv, dposv

from beat2g1.retarget.se3 import frame_error, frame_jacobian

try:  # mink's compiled Lie operations (what its FrameTask uses); the numpy path gives the same values
    from mink.lie import _lie_ops_c as _native
except ImportError:  # pragma: no cover - mink built without its C extension
    _native = None

#: DAQP's stand-in for an absent bound.
INFINITY = 1e30
#: DAQP's constraint sense flag of an equality row.
EQUALITY = 5
#: m or rad: a bound or row the equality-constrained step misses by less than this counts as met.
FEASIBLE = 1e-12


class StepInfeasible(RuntimeError):
    """DAQP found no step that satisfies the held tasks and the bounds (exit flag in the message)."""


@dataclass(frozen=True)
class FrameTasks:
    """The frame tasks of one step problem: MuJoCo body ids ``(K,)``, cost vectors ``(K, 6)`` (translation, then
    rotation) and the LM damping shared by all of them."""

    bodies: np.ndarray
    costs: np.ndarray
    lm_damping: float


class LeanStep:
    """One model's step problem (module docstring); reused frame after frame, nothing allocated per call.

    Args:
        model: the MuJoCo model (the G1).
        tasks: the frame tasks.
        posture_cost: ``(nv,)`` posture cost per tangent coordinate (0 on the free base).
        damping: mink's ``damping``.
        limit_gain: mink ``ConfigurationLimit.gain``.
        velocity: ``(nv - 6,)`` joint speed limits (rad/s), or None.
    """

    def __init__(self, model: mujoco.MjModel, tasks: FrameTasks, posture_cost: np.ndarray, damping: float,
                 limit_gain: float = 0.95, velocity: np.ndarray | None = None):
        self.model, self.tasks = model, tasks
        self.nv = model.nv
        count = len(tasks.bodies)
        self.posture_cost = np.asarray(posture_cost, dtype=np.float64)
        self.damping, self.limit_gain = float(damping), float(limit_gain)
        self.velocity = None if velocity is None else np.asarray(velocity, dtype=np.float64)
        self.lower, self.upper = model.jnt_range[1:, 0].copy(), model.jnt_range[1:, 1].copy()
        self._jac_pos = np.zeros((count, 3, self.nv))
        self._jac_rot = np.zeros((count, 3, self.nv))
        self._bounds_low = np.full(self.nv, -INFINITY)
        self._bounds_high = np.full(self.nv, INFINITY)
        self._posture_error = np.zeros(self.nv)
        self._frame, self._error = np.zeros((count, 7)), np.zeros((count, 6))
        self._body_list, self._task_range = [int(b) for b in tasks.bodies], range(count)
        self._posture_weight = self.posture_cost**2
        self._diagonal = self._posture_weight + self.damping
        self._rows, self._upper, self._lower = np.zeros((64, self.nv)), np.zeros(self.nv + 64), np.zeros(self.nv + 64)
        self._kkt, self._kkt_rhs = np.zeros((self.nv + 64, self.nv + 64)), np.zeros(self.nv + 64)
        self.calls = {"kkt": 0, "daqp": 0}   # steps the KKT solve settled, and steps DAQP did
        self._sense = np.zeros(self.nv + 64, dtype=np.int32)
        self._jlog = np.zeros((count, 6, 6))
        self._body_jac, self._jacobian = np.zeros((count, 6, self.nv)), np.zeros((count, 6, self.nv))

    def residuals(self, data: mujoco.MjData, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Errors ``(K, 6)`` and Jacobians ``(K, 6, nv)`` of every frame task at ``data`` (after ``mj_kinematics``
        and ``mj_comPos``) for targets ``(K, 7)``: wxyz quaternion, then position.

        With mink's compiled Lie operations (``mink.lie._lie_ops_c``, the ones its ``FrameTask`` calls) each
        task costs a few C calls; without them, :mod:`beat2g1.retarget.se3` computes the same in numpy."""
        bodies = self.tasks.bodies
        jac_pos, jac_rot = self._jac_pos, self._jac_rot
        for k, body in enumerate(self._body_list):
            mujoco.mj_jacBody(self.model, data, jac_pos[k], jac_rot[k], body)
        rotation = data.xmat[bodies].reshape(-1, 3, 3)
        if _native is None:
            error = frame_error(data.xquat[bodies], data.xpos[bodies], targets[:, :4], targets[:, 4:], rotation)
            return error, frame_jacobian(error, rotation, jac_pos, jac_rot)
        error, jlog, frame = self._error, self._jlog, self._frame
        frame[:, :4], frame[:, 4:] = data.xquat[bodies], data.xpos[bodies]
        for k in self._task_range:
            error[k] = _native.se3_rminus(targets[k], frame[k])
            jlog[k] = _native.se3_jlog(_native.se3_inverse_multiply(targets[k], frame[k]))
        rotation_t = np.swapaxes(rotation, 1, 2)                  # world-aligned -> body Jacobian
        body_jac = self._body_jac
        np.matmul(rotation_t, jac_pos, out=body_jac[:, :3])
        np.matmul(rotation_t, jac_rot, out=body_jac[:, 3:])
        np.matmul(jlog, body_jac, out=self._jacobian)
        np.negative(self._jacobian, out=self._jacobian)
        return error, self._jacobian

    def errors(self, data: mujoco.MjData, targets: np.ndarray, tasks: list[int]) -> np.ndarray:
        """``(n, 6)`` the errors alone of ``tasks`` (indices into the frame tasks): a cheap convergence test."""
        out = np.empty((len(tasks), 6))
        bodies = self.tasks.bodies
        for row, k in enumerate(tasks):
            body = bodies[k]
            if _native is None:
                out[row] = frame_error(data.xquat[body], data.xpos[body], targets[k, :4], targets[k, 4:],
                                       data.xmat[body].reshape(3, 3))
            else:
                out[row] = _native.se3_rminus(targets[k], np.concatenate([data.xquat[body], data.xpos[body]]))
        return out

    def objective(self, qpos: np.ndarray, error: np.ndarray, jacobian: np.ndarray, cost: np.ndarray,
                  posture_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(H, c)`` of the QP with per-row costs ``cost (K, 6)`` of the frame tasks (0 for a row off the
        objective, e.g. held; mink's objective has whole tasks with their cost vectors) and the posture task."""
        weighted_error = (cost * error).reshape(-1)
        weighted_jacobian = (cost[:, :, None] * jacobian).reshape(-1, self.nv)
        mu = self.tasks.lm_damping * float(weighted_error @ weighted_error)
        posture = self._posture_error
        posture[6:] = qpos[7:] - posture_target                  # hinge joints: q - q* (mj_differentiatePos)
        H = weighted_jacobian.T @ weighted_jacobian
        H.flat[::self.nv + 1] += self._diagonal + mu
        c = weighted_error @ weighted_jacobian + self._posture_weight * posture
        return H, c

    def bounds(self, qpos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Simple bounds ``(low, high)`` ``(nv,)`` of the step: joint limits (with the limit gain) and speeds."""
        q = qpos[7:]
        low, high = self._bounds_low, self._bounds_high
        low[6:] = -self.limit_gain * (q - self.lower)
        high[6:] = self.limit_gain * (self.upper - q)
        if self.velocity is not None:
            np.maximum(low[6:], -self.velocity * dt, out=low[6:])
            np.minimum(high[6:], self.velocity * dt, out=high[6:])
        return low, high

    def solve(self, H: np.ndarray, c: np.ndarray, low: np.ndarray, high: np.ndarray,
              equality: tuple[np.ndarray, np.ndarray] | None = None,
              inequality: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The step ``d (nv,)`` of ``H, c``, simple bounds, equality rows ``A d = b`` and rows ``G d <= h``: the
        equality-constrained minimiser where it meets the bounds and rows (module docstring), else DAQP's.

        Raises:
            StepInfeasible: DAQP's exit flag is not positive.
        """
        step = self._equality_constrained(H, c, equality)
        if step is not None and np.all(step >= low - FEASIBLE) and np.all(step <= high + FEASIBLE) and (
                inequality is None or np.all(inequality[0] @ step <= inequality[1] + FEASIBLE)):
            self.calls["kkt"] += 1
            return step
        self.calls["daqp"] += 1
        nv = self.nv
        m_eq = 0 if equality is None else len(equality[1])
        m_in = 0 if inequality is None else len(inequality[1])
        count = m_eq + m_in
        self._reserve(count)
        upper, lower, sense = self._upper[:nv + count], self._lower[:nv + count], self._sense[:nv + count]
        upper[:nv], lower[:nv], sense[:] = high, low, 0
        rows = self._rows[:count]
        if m_eq:
            rows[:m_eq] = equality[0]
            upper[nv:nv + m_eq] = lower[nv:nv + m_eq] = equality[1]
            sense[nv:nv + m_eq] = EQUALITY
        if m_in:
            rows[m_eq:] = inequality[0]
            upper[nv + m_eq:] = inequality[1]
            lower[nv + m_eq:] = -INFINITY
        step, _, flag, _ = daqp.solve(H, c, rows, upper, lower, sense)
        if flag <= 0:
            raise StepInfeasible(f"DAQP exit flag {flag}")
        return step

    def _equality_constrained(self, H: np.ndarray, c: np.ndarray, equality: tuple[np.ndarray, np.ndarray] | None
                              ) -> np.ndarray | None:
        """``argmin 1/2 d'H d + c'd`` s.t. ``A d = b``: the KKT system ``[[H, A'], [A, 0]] [d; l] = [-c; b]`` by
        LU (a Cholesky solve of ``H`` without equalities); None if it is singular (dependent held rows)."""
        nv = self.nv
        if equality is None or not len(equality[1]):
            _, step, info = dposv(H, -c)
            return step if info == 0 else None
        A, b = equality
        size = nv + len(b)
        self._reserve(len(b))
        kkt, rhs = self._kkt[:size, :size], self._kkt_rhs[:size]
        kkt[:nv, :nv], kkt[:nv, nv:], kkt[nv:, :nv], kkt[nv:, nv:] = H, A.T, A, 0.0
        rhs[:nv], rhs[nv:] = -c, b
        _, _, solution, info = dgesv(kkt, rhs)
        return solution[:nv] if info == 0 else None

    def _reserve(self, count: int) -> None:
        """Grow the preallocated constraint storage to ``count`` rows."""
        if count > len(self._rows):
            nv = self.nv
            self._rows = np.zeros((2 * count, nv))
            self._upper, self._lower = np.zeros(nv + 2 * count), np.zeros(nv + 2 * count)
            self._sense = np.zeros(nv + 2 * count, dtype=np.int32)
            self._kkt, self._kkt_rhs = np.zeros((nv + 2 * count, nv + 2 * count)), np.zeros(nv + 2 * count)
