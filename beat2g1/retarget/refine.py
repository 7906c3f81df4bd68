"""Whole-clip refinement: Gauss-Newton over all frames with an acceleration penalty and the solve's constraints.

From the per-frame pass's configurations ``q_t``, each Gauss-Newton iteration solves for tangent displacements
``d_t`` (MuJoCo's ``qvel`` layout, frame-major) minimising

    sum_t [ 1/2 sum_k |c_k (e_tk + J_tk d_t)|^2_(rows not held) + 1/2 |c_p (q_t - q*_t + d_t)|^2 + 1/2 mu_t |d_t|^2
            + 1/2 |c_c (c_t - c*_t + J_c,t d_t)|^2 ]
    + 1/2 sum_t |w o (a_t + d_{t+1} - 2 d_t + d_{t-1})|^2
    + 1/2 rho_in sum_i max(0, g_i . d - s_i)^2

with the per-frame objective of :mod:`beat2g1.retarget.step` (mink's frame tasks, each under a Huber loss
beyond ``robust_distance_m`` of position error, and posture; its damping and LM term ``mu_t`` as a proximal
term; where balance is planned, the horizontal centre of mass ``c_t`` towards its planned path ``c*_t`` with cost
``c_c``, :mod:`beat2g1.retarget.balance`),
``a_t = (q_{t+1} - q_t) - (q_t - q_{t-1})`` the trajectory's second difference in
the tangent space (hinges and the world-frame base position exactly, the base rotation through
``log(R_t^T R_{t+1})`` to first order), weighted per coordinate by ``w`` (:class:`RefineSpec`: per joint group,
in cost per rad or m per frame^2), subject to the held rows ``e_tkr + J_tkr d_t = 0`` (planted feet; feet lifting or
landing) **exactly**.  The inequalities ``g_i . d <= s_i`` (unit-norm rows: every sole point above its floor bound,
joints within their limits and speed limits, protected hull pairs at least their margin apart; ``s_i`` the current
slack less a small buffer) enter as one-sided quadratic penalties: a row whose slack is used up at the current
iterate pulls the step back onto its bound with weight ``rho_in``, and the next iteration, linearised again, sees
which rows are active then.  Each step is accepted only if it lowers the merit (the objective plus those penalties
on the true, nonlinear violations, and ``merit_penalty`` times the held rows' residuals); a rejected step is tried
again with Levenberg-Marquardt damping, ``damping_growth`` times more each time, and a window whose first step is
never accepted, or whose held rows stay more than ``held_fallback_m`` off (a held foot out of reach), keeps its
per-frame result (counted, with the reason).

The held rows are imposed by the method of multipliers on a banded system (:mod:`beat2g1.retarget.banded`): with
penalty ``rho_eq`` on the unit-norm rows, ``H + rho_eq A^T A + rho_in G_a^T G_a`` is factored once per iteration and
the multipliers ``lambda <- lambda + rho_eq (A d - b)`` converge in a few back-substitutions (each a factor
``|H| / rho_eq`` closer).  Time and memory are linear in the clip length; clips longer than ``window_frames`` are
refined in overlapping windows whose first two frames are fixed at the previous window's result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.retarget.banded import BandedSystem
from beat2g1.retarget.clearance import Clearance, ClearanceRows
from beat2g1.retarget.problem import ClipProblem
from beat2g1.retarget.se3 import frame_error, frame_jacobian
from beat2g1.robot import G1, BodyPoses, fk
from beat2g1.robot.jacobians import body_jacobians, centre_of_mass, com_jacobians, joint_axes, point_jacobians
from beat2g1.rotations import matrix_to_quat_wxyz, quat_conjugate, quat_multiply, so3_log

#: Inequality kinds, in the order of :attr:`RefineReport.rows`.
KINDS = ("floor", "limit", "speed", "clearance")


@dataclass(frozen=True)
class RefineSpec:
    """Whole-clip refinement settings.

    ``acceleration_weights`` maps a joint-name fragment (or ``"base_position"``, ``"base_rotation"``) to the
    weight ``w`` of its second difference (cost per rad, or per m, per frame^2), first match wins, each with
    its reason; ``acceleration_default`` for the rest.
    """

    iterations: int = 2             # Gauss-Newton iterations at most
    acceleration_default: float = 1.0
    acceleration_weights: tuple[tuple[str, float, str], ...] = (
        ("base_position", 30.0, "the pelvis carries every body: a held foot switching on or off jolts it (measured "
                                "on the real BEAT2 take: pelvis and hips dominate the body jerk p99 at 3)"),
        ("base_rotation", 10.0, "as the pelvis position"),
        ("knee", 20.0, "a near-straight knee amplifies pelvis-height changes, and a step's lift is quick (plan.py); "
                       "at 5 the PHUMA kick's stance knee had 8x the subject's high-frequency share"),
        ("hip", 5.0, "the legs carry the pelvis's jolts to the feet"),
        ("ankle", 2.0, "the foot's own plan is smooth (plan.py); stiffer, a held foot fights it"),
        ("shoulder_yaw", 2.0, "the upper arm's twist is weakly set by the arm targets"),
    )
    equality_penalty: float = 1e6   # rho_eq per unit-norm held row (cost units)
    multiplier_iterations: int = 8  # back-substitutions per factorisation, at most
    tolerance: float = 1e-7         # m or rad: held rows this close are satisfied
    inequality_penalty: float = 1e4  # rho_in, cost per m^2 or rad^2 of a used-up floor, limit or speed row
    clearance_penalty: float = 300.0  # rho_in of a clearance row: softer, so a hand resting against the thigh
    #                                   settles a few mm inside its 1 cm margin instead of jolting in and out
    floor_buffer: float = 5e-4      # m: sole points are pushed back above floor + this
    limit_buffer: float = 0.005     # rad: joints are pushed back inside their limits by this
    speed_buffer: float = 0.02      # share of a joint's speed limit kept unused
    watch: float = 0.05             # m or rad: inequality rows this close to their bound are linearised
    merit_penalty: float = 100.0    # cost per m or rad of held-row residual, in a step's acceptance test
    retries: int = 3                # a rejected step is solved again with more damping this often ...
    damping_start: float = 1.0      # ... first with this damping (cost per rad^2 or m^2) ...
    damping_growth: float = 10.0    # ... then this many times more each time
    step_tolerance: float = 1e-3    # rad or m: a step no larger than this ends the iterations
    joins: int = 1                  # re-solves per step for inequality rows the step itself violates
    violation_tolerance: float = 1e-4  # m or rad: a step leaving every constraint met to this ends the iterations
    held_fallback_m: float = 0.02     # a window whose held rows stay further off than this (a held foot out of reach;
    #                                   a refined step misses them by its second-order term, up to ~5 mm) keeps its
    #                                   per-frame result
    robust_distance_m: float = 0.05    # a task farther than this from its target weighs as if this far (Huber): an
    #                                    unreachable target does not drag the rest of the body after it
    clearance_tolerance: float = 0.002  # m a protected pair may come inside its margin
    window_frames: int = 300
    overlap_frames: int = 40


@dataclass(frozen=True)
class RefineReport:
    """What the refinement did: Gauss-Newton iterations accepted and factorisations, over all windows; the
    inequality rows used up in the last iteration by kind (:data:`KINDS`); the largest held-row residual after the
    last solve (m or rad); the windows that kept their per-frame result, with the reason; the frames whose held
    rows were then met by Newton steps (:func:`meet_held_rows`), and those projected onto all their constraints
    exactly (:meth:`~beat2g1.retarget.framepass.FramePass.project`)."""

    iterations: int
    factorisations: int
    rows: dict[str, int]
    held_residual: float
    fallback_windows: tuple[str, ...]
    newton_frames: int = 0
    projected_frames: int = 0


def acceleration_weights(robot: G1, spec: RefineSpec) -> np.ndarray:
    """``(nv,)`` the per-coordinate weights ``w`` of :class:`RefineSpec`."""
    names = ["base_position"] * 3 + ["base_rotation"] * 3 + list(robot.joint_names)
    table = spec.acceleration_weights
    return np.array([next((w for fragment, w, _ in table if fragment in name), spec.acceleration_default)
                     for name in names])


def tangent_difference(qpos: np.ndarray) -> np.ndarray:
    """``(T - 1, nv)`` ``q_{t+1} - q_t`` in the tangent space: world base displacement, the base rotation
    ``log(R_t^T R_{t+1})`` in the pelvis frame, hinge differences (MuJoCo's ``mj_differentiatePos``)."""
    out = np.empty((len(qpos) - 1, qpos.shape[1] - 1))
    out[:, :3] = np.diff(qpos[:, :3], axis=0)
    out[:, 3:6] = so3_log(quat_multiply(quat_conjugate(qpos[:-1, 3:7]), qpos[1:, 3:7]))
    out[:, 6:] = np.diff(qpos[:, 7:], axis=0)
    return out


def integrate(qpos: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """``q ⊕ d`` per frame (MuJoCo's ``mj_integratePos`` with ``dt = 1``): base position in the world, base
    rotation ``R exp(d_w)`` in the pelvis frame, hinges added."""
    out = qpos.copy()
    out[:, :3] += delta[:, :3]
    angle = np.linalg.norm(delta[:, 3:6], axis=1, keepdims=True)
    half = 0.5 * angle
    axis = delta[:, 3:6] / np.maximum(angle, 1e-300)
    step = np.concatenate([np.cos(half), np.sin(half) * axis], axis=1)
    quat = quat_multiply(qpos[:, 3:7], step)
    out[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    out[:, 7:] += delta[:, 6:]
    return out


@dataclass
class _Model:
    """One Gauss-Newton iteration's quadratic model at ``qpos``: per-frame Hessian blocks ``(T, nv, nv)`` (tasks,
    posture, damping, and the held rows' penalty ``rho_eq A^T A``) and gradient ``(T, nv)`` (tasks, posture,
    damping, accelerations), the held rows ``A d = b`` and the inequality rows
    ``G d <= s`` (padded per frame: ``(T, M, nv)``, ``(T, M)``, kinds ``(T, M)`` with -1 unused), the speed rows
    (frame, tangent column, sign, slack), and the clearance rows they came from."""

    blocks: np.ndarray
    gradient: np.ndarray
    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    s: np.ndarray
    kind: np.ndarray
    speed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    clearance: ClearanceRows | None

    def restricted(self, columns: np.ndarray) -> _Model:
        """The model in the tangent coordinates ``columns`` only (``(nv,)`` bool, the base's six among them), the
        others held at zero: blocks, gradient and rows cut to those columns, speed rows of the others dropped."""
        index = np.flatnonzero(columns)
        new = np.cumsum(columns) - 1                       # a kept column's index in the restricted model
        f, c, sign, slack = self.speed
        keep = columns[c]
        return _Model(self.blocks[:, index][:, :, index], self.gradient[:, index], self.A[..., index], self.b,
                      self.G[..., index], self.s, self.kind, (f[keep], new[c[keep]], sign[keep], slack[keep]),
                      self.clearance)


class Refiner:
    """Refines clips of one robot (module docstring)."""

    def __init__(self, robot: G1, spec: RefineSpec, clearance: Clearance | None = None):
        self.robot, self.spec, self.clearance = robot, spec, clearance
        self.nv = 6 + robot.joint_lower.size
        self.weights = acceleration_weights(robot, spec)
        self.lower, self.upper = robot.joint_lower, robot.joint_upper

    def __call__(self, problem: ClipProblem, qpos: np.ndarray, clearance_rows: ClearanceRows | None = None,
                 bounds: tuple[BodyPoses, np.ndarray] | None = None) -> tuple[np.ndarray, RefineReport]:
        """The refined ``qpos (T, 36)`` and what it took.  ``clearance_rows``: clearance rows linearised at ``qpos``
        (the per-frame pass's last checks); ``bounds``: poses and the protected pairs' distance lower bounds on them
        ``(T, P)``, from which later iterations find the pairs to measure (None: their bounding spheres)."""
        frames, spec = len(qpos), self.spec
        out = qpos.copy()
        totals = {"factorisations": 0, "iterations": 0, "held_residual": 0.0}
        rows: dict[str, int] = {}
        fallback: list[str] = []
        start = 0
        while start < frames:
            stop = frames if frames - start <= spec.window_frames else start + spec.window_frames
            fixed = 2 if start > 0 else 0
            lo = start - fixed
            known = None if bounds is None else (_frames_of(bounds[0], np.arange(lo, stop)), bounds[1][lo:stop])
            refined, info = self._window(problem.window(lo, stop), out[lo:stop], fixed,
                                         _window_rows(clearance_rows, lo, stop), known)
            if info["fallback"]:
                fallback.append(f"frames {lo}-{stop}: {info['fallback']}")
            keep = stop if stop == frames else stop - spec.overlap_frames // 2
            out[start:keep] = refined[fixed:fixed + keep - start]
            totals["factorisations"] += info["factorisations"]
            totals["iterations"] += info["iterations"]
            totals["held_residual"] = max(totals["held_residual"], info["held_residual"])
            for key, value in info["rows"].items():
                rows[key] = rows.get(key, 0) + value
            if stop == frames:
                break
            start = keep
        return out, RefineReport(totals["iterations"], totals["factorisations"], rows, totals["held_residual"],
                                 tuple(fallback))

    # -----------------------------------------------------------------------------------------------------------
    def _window(self, problem: ClipProblem, qpos: np.ndarray, fixed: int, clearance_rows: ClearanceRows | None,
                bounds) -> tuple[np.ndarray, dict]:
        """Gauss-Newton iterations on one window, each step accepted only if it lowers the merit (docstring)."""
        spec = self.spec
        info = {"factorisations": 0, "iterations": 0, "held_residual": 0.0, "rows": {}, "fallback": ""}
        current, merit = qpos, None
        for iteration in range(spec.iterations):
            if (iteration > 0 or clearance_rows is None) and self.clearance is not None:
                poses = fk(current[:, :3], current[:, 3:7], current[:, 7:], self.robot, sole_points=False)
                clearance_rows, _ = (self.clearance.measure(poses) if bounds is None
                                     else self.clearance.measure(poses, *bounds))
            model = self._model(problem, current, clearance_rows)
            solved, weights = ((model, self.weights) if problem.columns is None
                               else (model.restricted(problem.columns), self.weights[problem.columns]))
            if merit is None:
                merit, _, held = self._merit(problem, current, model, np.zeros_like(current[:, 1:]))
            damping, accepted = 0.0, False
            for _ in range(spec.retries + 1):
                try:
                    delta, residual, factorisations = self._solve(solved, weights, fixed, damping)
                except np.linalg.LinAlgError as error:
                    info["fallback"] = f"{type(error).__name__}: {error}"
                    return qpos, info
                info["factorisations"] += factorisations
                if problem.columns is not None:
                    delta = _expanded(delta, problem.columns)
                if not np.isfinite(delta).all():
                    info["fallback"] = "the step was not finite"
                    return qpos, info
                moved = integrate(current, delta)
                trial, violation, trial_held = self._merit(problem, moved, model, delta)
                if trial <= merit:
                    current, merit, accepted, held = moved, trial, True, trial_held
                    info["held_residual"] = residual
                    break
                damping = max(spec.damping_start, damping * spec.damping_growth)
            if not accepted:
                if iteration == 0:
                    info["fallback"] = "no step lowered the merit (objective, penalties and held-row residuals)"
                break
            info["iterations"] += 1
            info["rows"] = {name: int((model.kind == k).sum()) for k, name in enumerate(KINDS)}
            info["rows"]["speed"] = int(model.speed[0].size)
            if np.abs(delta).max() < spec.step_tolerance or violation < spec.violation_tolerance:
                break   # converged, or every constraint met to the tolerance: another linearisation adds little
        if held > spec.held_fallback_m:
            info["fallback"] = (f"held rows {1000 * held:.1f} mm (or mrad) off after the refinement: a held foot "
                                "out of reach")
            return qpos, info
        return current, info

    def _merit(self, problem: ClipProblem, qpos: np.ndarray, model: _Model, delta: np.ndarray
               ) -> tuple[float, float]:
        """The objective at ``qpos`` with the inequality penalties on the true violations (the clearance rows'
        linearised at the model's point and moved by ``delta``), plus ``merit_penalty`` times the held rows'
        absolute residuals; and the largest violation of any of them (m or rad)."""
        spec = self.spec
        poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], self.robot, sole_points=True)
        bodies = problem.bodies
        rotation = poses.rotations[:, bodies]
        error = frame_error(matrix_to_quat_wxyz(rotation), poses.positions[:, bodies], problem.target_quat,
                            problem.target_pos, rotation)
        squares = np.sum((problem.costs[None] * error * ~problem.held) ** 2, axis=2)       # (T, K)
        distance = np.linalg.norm(error[..., :3], axis=2)
        delta_m = spec.robust_distance_m
        far = distance > delta_m
        value = 0.5 * float(np.sum(np.where(far, squares * (2.0 * delta_m / np.where(far, distance, 1.0)
                                                            - (delta_m / np.where(far, distance, 1.0)) ** 2),
                                            squares)))
        value += 0.5 * float(np.sum((problem.posture_cost[6:] * (qpos[:, 7:] - problem.posture_target)) ** 2))
        if problem.com_target is not None:
            com = centre_of_mass(self.robot, poses)[:, :2]
            value += 0.5 * problem.com_cost**2 * float(np.sum((com - problem.com_target) ** 2))
        if len(qpos) >= 3:
            value += 0.5 * float(np.sum((np.diff(tangent_difference(qpos), axis=0) * self.weights) ** 2))
        used = [np.maximum(problem.floor[:, :, None] + spec.floor_buffer - poses.sole_points[..., 2], 0.0)]
        q = qpos[:, 7:]
        used += [np.maximum(q - (self.upper - spec.limit_buffer), 0.0),
                 np.maximum((self.lower + spec.limit_buffer) - q, 0.0)]
        if len(qpos) >= 2:
            limit = (1.0 - spec.speed_buffer) * problem.velocity / problem.fps
            used.append(np.maximum(np.abs(np.diff(q, axis=0)) - limit, 0.0))
        value += 0.5 * spec.inequality_penalty * sum(float(np.sum(u**2)) for u in used)
        held = np.abs(error[problem.held])
        worst = max([float(u.max(initial=0.0)) for u in used] + [float(held.max(initial=0.0))])
        clearance = model.clearance
        if clearance is not None and len(clearance.frame):
            predicted = clearance.distance + np.einsum("nj,nj->n", clearance.jacobian, delta[clearance.frame])
            inside = np.maximum(clearance.margin - predicted, 0.0)
            value += 0.5 * spec.clearance_penalty * float(np.sum(inside**2))
            worst = max(worst, float(inside.max(initial=0.0)) - spec.clearance_tolerance)
        return value + spec.merit_penalty * float(held.sum()), worst, float(held.max(initial=0.0))

    def _model(self, problem: ClipProblem, qpos: np.ndarray, clearance_rows: ClearanceRows | None) -> _Model:
        """The quadratic model and constraint rows at ``qpos`` (:class:`_Model`)."""
        robot, nv = self.robot, self.nv
        frames = len(qpos)
        poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=True)
        axes = joint_axes(robot, poses)
        bodies = problem.bodies
        jac_pos, jac_rot = body_jacobians(robot, poses, bodies, axes)                  # (T, K, 3, nv)
        rotation = poses.rotations[:, bodies]
        error = frame_error(matrix_to_quat_wxyz(rotation), poses.positions[:, bodies], problem.target_quat,
                            problem.target_pos, rotation)                              # (T, K, 6)
        jacobian = frame_jacobian(error, rotation, jac_pos, jac_rot)                   # (T, K, 6, nv)
        # Huber weights (IRLS): a task farther than ``robust_distance_m`` from its target counts as if that far.
        distance = np.linalg.norm(error[..., :3], axis=2)                              # (T, K)
        robust = np.sqrt(np.minimum(1.0, self.spec.robust_distance_m / np.maximum(distance, 1e-12)))
        cost = problem.costs[None] * ~problem.held * robust[..., None]                 # (T, K, 6)
        we = (cost * error).reshape(frames, -1)
        wj = (cost[..., None] * jacobian).reshape(frames, -1, nv)
        blocks = np.matmul(np.swapaxes(wj, 1, 2), wj)                                 # batched BLAS
        gradient = np.matmul(np.swapaxes(wj, 1, 2), we[..., None])[..., 0]
        mu = problem.lm_damping * np.einsum("tr,tr->t", we, we) + problem.damping
        pc2 = problem.posture_cost**2
        diagonal = np.arange(nv)
        blocks[:, diagonal, diagonal] += pc2 + mu[:, None]
        gradient[:, 6:] += pc2[6:] * (qpos[:, 7:] - problem.posture_target)
        if frames >= 3:  # second differences of the trajectory, and their gradient w^2 D^T a
            acceleration = np.diff(tangent_difference(qpos), axis=0) * self.weights**2
            gradient[:-2] += acceleration
            gradient[1:-1] -= 2.0 * acceleration
            gradient[2:] += acceleration
        # Held rows J d = -e (unit norm), padded per frame.
        t, k, r = np.nonzero(problem.held)
        A, b = _pad(t, jacobian[t, k, r], -error[t, k, r], frames, nv)
        blocks += self.spec.equality_penalty * np.matmul(np.swapaxes(A, 1, 2), A)
        if problem.com_target is not None:   # the planned CoM path: c(q) + J d towards it, cost com_cost per m
            com, jac = com_jacobians(robot, poses, axes)
            wj = problem.com_cost * jac[:, :2]                                          # (T, 2, nv)
            blocks += np.matmul(np.swapaxes(wj, 1, 2), wj)
            error = problem.com_cost * (com[:, :2] - problem.com_target)
            gradient += np.matmul(np.swapaxes(wj, 1, 2), error[..., None])[..., 0]
        G, s, kind = self._inequalities(problem, qpos, poses, axes, clearance_rows)
        return _Model(blocks, gradient, A, b, G, s, kind, self._speed(problem, qpos), clearance_rows)

    def _inequalities(self, problem, qpos, poses, axes, clearance_rows):
        """Rows ``g . d <= s`` near their bound (within ``watch``), unit norm, padded per frame: sole points above
        their floor bound, joints within their limits, protected pairs apart by their margin."""
        robot, nv, spec = self.robot, self.nv, self.spec
        frames = len(qpos)
        parts = []
        soles = poses.sole_points                                                       # (T, 2, N, 3)
        slack = soles[..., 2] - problem.floor[:, :, None] - spec.floor_buffer          # (T, 2, N)
        stance = problem.held[:, problem.feet].all(axis=2)                             # held flat anyway
        tt, ff, nn = np.nonzero((slack < spec.watch) & ~stance[:, :, None])
        if tt.size:
            sub = _frames_of(poses, tt)
            points = soles[tt, ff, nn][:, None]
            jz = point_jacobians(robot, sub, problem.bodies[problem.feet][ff][:, None], points,
                                 (axes[0][tt], axes[1][tt]))[:, 0, 2]
            parts.append((tt, -jz, slack[tt, ff, nn], 0))
        q = qpos[:, 7:]
        for sign, gap in ((1.0, self.upper - spec.limit_buffer - q), (-1.0, q - self.lower - spec.limit_buffer)):
            tt, jj = np.nonzero(gap < spec.watch)
            if tt.size:
                rows = np.zeros((tt.size, nv))
                rows[np.arange(tt.size), 6 + jj] = sign
                parts.append((tt, rows, gap[tt, jj], 1))
        if clearance_rows is not None and len(clearance_rows.frame):
            c = clearance_rows
            parts.append((c.frame, -c.jacobian, c.distance - c.margin, 3))
        if not parts:
            return np.zeros((frames, 1, nv)), np.ones((frames, 1)), np.full((frames, 1), -1)
        frame = np.concatenate([p[0] for p in parts])
        rows = np.concatenate([p[1] for p in parts])
        keep = np.linalg.norm(rows, axis=1) > 1e-9
        kinds = np.concatenate([np.full(p[0].size, p[3]) for p in parts])[keep]
        frame, rows, slack = frame[keep], rows[keep], np.concatenate([p[2] for p in parts])[keep]
        G, s = _pad(frame, rows, slack, frames, nv)
        kind = _pad(frame, np.ones((frame.size, 1)), kinds + 1.0, frames, 1, normalise=False)[1]
        return G, s, kind.astype(int) - 1

    def _speed(self, problem: ClipProblem, qpos: np.ndarray):
        """Joint speed rows between frames t and t + 1 near the limit: ``sign (d_{t+1,j} - d_{t,j}) <= slack``."""
        if len(qpos) < 2:
            return np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0)
        step = np.diff(qpos[:, 7:], axis=0)
        limit = (1.0 - self.spec.speed_buffer) * problem.velocity / problem.fps
        parts = []
        for sign in (1.0, -1.0):
            tt, jj = np.nonzero(limit - sign * step < self.spec.watch)
            parts.append((tt, 6 + jj, np.full(tt.size, sign), limit[jj] - sign * step[tt, jj]))
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))

    def _solve(self, model: _Model, weights: np.ndarray, fixed: int, damping: float
               ) -> tuple[np.ndarray, float, int]:
        """The step: the method of multipliers for the held rows, one-sided penalties for the inequality rows whose
        slack is used up (module docstring); ``damping`` is added to every coordinate.  Rows the step itself would
        violate join the penalised set and the step is solved again (``joins`` times at most).  Returns the step,
        the largest held-row residual of its linear model and the factorisations it took."""
        spec = self.spec
        used = (model.kind >= 0) & (model.s < 0.0)
        f, c, sign, slack = model.speed
        hit = slack < 0.0
        for round_ in range(spec.joins + 1):
            delta, worst = self._penalised(model, weights, used, hit, fixed, damping)
            joining = (model.kind >= 0) & ~used & (np.matmul(model.G, delta[..., None])[..., 0] > model.s)
            step = sign * (delta[f + 1, c] - delta[f, c]) if f.size else np.zeros(0)
            hitting = ~hit & (step > slack)
            if fixed:
                joining[:fixed] = False
            if round_ == spec.joins or not (joining.any() or hitting.any()):
                return delta, worst, round_ + 1
            used, hit = used | joining, hit | hitting
        raise AssertionError("unreachable")

    def _penalised(self, model: _Model, weights: np.ndarray, used: np.ndarray, hit: np.ndarray, fixed: int,
                   damping: float) -> tuple[np.ndarray, float]:
        """One factorisation and the multiplier iterations, with the inequality rows ``used`` and speed rows
        ``hit`` penalised."""
        spec = self.spec
        frames, nv = model.gradient.shape
        rho, rho_in = spec.equality_penalty, spec.inequality_penalty
        weight = np.where(model.kind == KINDS.index("clearance"), spec.clearance_penalty / rho_in, 1.0)
        G = (used * np.sqrt(weight))[..., None] * model.G
        f, c, sign, slack = model.speed
        system = BandedSystem(frames, nv)
        blocks = model.blocks + rho_in * np.matmul(np.swapaxes(G, 1, 2), G)
        if damping:
            blocks = blocks + damping * np.eye(nv)
        system.add_blocks(blocks)
        system.add_second_differences(weights)
        if hit.any():
            system.add_first_differences(f[hit], c[hit], rho_in)
        if fixed:
            system.fix(np.arange(fixed))
        factor = system.factor()
        target = (np.sqrt(weight) * model.s)[..., None]
        base = -model.gradient + rho_in * np.matmul(np.swapaxes(G, 1, 2), target)[..., 0]
        if hit.any():  # rho_in * a * s for rows a = sign (e_{t+1,j} - e_{t,j})
            flat = base.reshape(-1)
            index = f[hit] * nv + c[hit]
            np.add.at(flat, index + nv, rho_in * sign[hit] * slack[hit])
            np.add.at(flat, index, -rho_in * sign[hit] * slack[hit])
        lam = np.zeros(model.b.shape)
        At = np.swapaxes(model.A, 1, 2)
        worst = 0.0
        for _ in range(spec.multiplier_iterations):
            rhs = base - np.matmul(At, (lam - rho * model.b)[..., None])[..., 0]
            if fixed:
                rhs[:fixed] = 0.0
            delta = BandedSystem.solve(factor, rhs.reshape(-1)).reshape(frames, nv)
            residual = np.matmul(model.A, delta[..., None])[..., 0] - model.b
            if fixed:
                residual[:fixed] = 0.0
            lam += rho * residual
            worst = float(np.abs(residual).max(initial=0.0))
            if worst < spec.tolerance:
                break
        return delta, worst


def meet_held_rows(robot: G1, problem: ClipProblem, qpos: np.ndarray, frames: np.ndarray, tolerance: float,
                   steps: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``qpos`` with the held rows of ``frames`` met to ``tolerance`` (m or rad) by minimum-norm Newton steps,
    frame by frame but vectorised: ``d = -J^T (J J^T)^-1 e`` on the held rows' errors ``e`` and Jacobians ``J``
    (a refined clip misses them by its last linearisation's second-order term, micrometres to a millimetre).
    Returns the configurations and the frames whose held rows still miss after ``steps``."""
    out = qpos.copy()
    frames = np.asarray(frames)
    for _ in range(steps):
        if not frames.size:
            break
        sub = out[frames]
        poses = fk(sub[:, :3], sub[:, 3:7], sub[:, 7:], robot, sole_points=False)
        bodies = problem.bodies
        rotation = poses.rotations[:, bodies]
        error = frame_error(matrix_to_quat_wxyz(rotation), poses.positions[:, bodies], problem.target_quat[frames],
                            problem.target_pos[frames], rotation)
        held = problem.held[frames]
        missing = (np.abs(np.where(held, error, 0.0)) > tolerance).any(axis=(1, 2))
        frames, sub, poses, error, held = (frames[missing], sub[missing], _frames_of(poses, np.flatnonzero(missing)),
                                           error[missing], held[missing])
        if not frames.size:
            break
        jac_pos, jac_rot = body_jacobians(robot, poses, bodies)
        jacobian = frame_jacobian(error, poses.rotations[:, bodies], jac_pos, jac_rot)
        t, k, r = np.nonzero(held)
        A, b = _pad(t, jacobian[t, k, r], -error[t, k, r], len(frames), jacobian.shape[-1])
        gram = np.matmul(A, np.swapaxes(A, 1, 2))
        unused = ~(np.abs(A).sum(axis=2) > 0)                     # padding rows: identity, zero right-hand side
        gram[unused] += np.eye(gram.shape[1])[None].repeat(len(frames), 0)[unused]
        delta = np.matmul(np.swapaxes(A, 1, 2), np.linalg.solve(gram, b[..., None]))[..., 0]
        out[frames] = integrate(sub, delta)
    return out, frames


def _pad(frame: np.ndarray, rows: np.ndarray, bound: np.ndarray, frames: int, width: int,
         normalise: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``(n, width)`` and bounds ``(n,)`` of frames ``frame (n,)`` as per-frame padded arrays ``(T, M, width)``,
    ``(T, M)`` (zeros where unused); with ``normalise``, rows (and bounds) scaled to unit norm, zero rows dropped."""
    if normalise:
        norm = np.linalg.norm(rows, axis=1)
        keep = norm > 1e-9
        frame, rows, bound = frame[keep], rows[keep] / norm[keep, None], bound[keep] / norm[keep]
    order = np.argsort(frame, kind="stable")
    frame, rows, bound = frame[order], rows[order], bound[order]
    counts = np.bincount(frame, minlength=frames)
    slot = np.arange(frame.size) - np.concatenate([[0], np.cumsum(counts)[:-1]])[frame]
    out_rows = np.zeros((frames, max(int(counts.max(initial=0)), 1), width))
    out_bound = np.zeros(out_rows.shape[:2])
    out_rows[frame, slot], out_bound[frame, slot] = rows, bound
    return out_rows, out_bound


def _expanded(delta: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """A step ``(T, n)`` in the tangent coordinates ``columns`` as a full step ``(T, nv)``, zero elsewhere."""
    out = np.zeros((len(delta), columns.size))
    out[:, columns] = delta
    return out


def _frames_of(poses: BodyPoses, frames: np.ndarray) -> BodyPoses:
    return BodyPoses(poses.positions[frames], poses.rotations[frames], None, poses.body_names, poses.asset_sha256)


def _window_rows(rows: ClearanceRows | None, start: int, stop: int) -> ClearanceRows | None:
    if rows is None:
        return None
    keep = (rows.frame >= start) & (rows.frame < stop)
    return ClearanceRows(rows.frame[keep] - start, rows.pair[keep], rows.distance[keep], rows.margin[keep],
                         rows.jacobian[keep])
