"""The default preset's per-frame pass: one lean IK step per frame, warm-started, with exact held feet.

Frame 0 starts from the standing pose at the pelvis target and takes up to ``first_frame_iterations`` steps; every
later frame starts from the previous frame's configuration and takes up to ``max_iterations`` steps, stopping as soon
as its held rows are met within ``HELD_TOLERANCE`` (smooth co-speech motion: one step; a foot landing where it was
not tracked closely: a few; the whole-clip refinement that follows converges the tasks jointly, so the pass need
not); frame 0 also steps until a step moves no joint by more than ``step_tolerance``.  Each step is
:class:`~beat2g1.retarget.step.LeanStep`'s QP with

* the plan's held rows as equalities (:class:`~beat2g1.retarget.problem.ClipProblem`); a QP they make infeasible
  (a held foot out of reach within one frame's joint speeds) is solved once more with them as heavy tasks
  instead (``ContactSpec.lock_position_cost``, ``lock_orientation_cost``), and the frame is counted;
* the sole points of every foot not in stance above its floor bound, as rows (watched within ``activation_m``);
Every frame is then checked on the collision model (:meth:`Clearance.measure
<beat2g1.retarget.clearance.Clearance.measure>`, vectorised over the clip: bounding-sphere bounds, exact hull
distances for the pairs within the activation distance); a frame where a protected pair comes more than
``tolerance_m`` inside its margin takes one more step from its result with those pairs' rows linearised there, and is
checked again (``RESOLVE_ROUNDS`` at most).  The last check's rows are the refinement's clearance rows.

With ``PASS_STRIDE = s > 1`` only every ``s``-th frame (and the last) is solved, each from the previous solved
frame with its speed bounds over the ``s`` frames between them, and the frames between are interpolated
(:func:`_interpolate`) for the check and the refinement to finish.  Measured on one core (perf/retarget.py's
inputs): ``s = 2`` cuts the pass by 28-34 % (real take 170 -> 122 us/frame) but the refinement then leaves more
frames unreached (sample clean takes: 217 -> 395 of 2,321 frames; mean target error 2.2 -> 2.4 mm), so the default
solves every frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from beat2g1.retarget.clearance import Clearance, ClearanceRows
from beat2g1.retarget.config import RetargetConfig
from beat2g1.retarget.problem import ClipProblem
from beat2g1.retarget.step import INFINITY, FrameTasks, LeanStep, StepInfeasible
from beat2g1.robot import G1, BodyPoses, fk

#: Linearised solves a projection takes at most, and the residual (m or rad) below which a constraint is met.
PROJECTION_STEPS = 3
PROJECTION_TOLERANCE = 1e-6
#: m or rad: a frame of the pass steps again while a held row is off by more than this.
HELD_TOLERANCE = 1e-3
#: Clearance checks, each followed by a step on the frames found inside their margin.
RESOLVE_ROUNDS = 2
#: Frames between the pass's solved frames; the ones between are interpolated.
PASS_STRIDE = 1


@dataclass(frozen=True)
class PassResult:
    """The pass's ``qpos (T, 36)``; per frame the steps taken, whether a QP failed (the frame kept its start),
    whether held rows fell back to heavy tasks and whether a clearance check asked for another step; the last
    check's clearance rows (linearised at ``qpos``) and every protected pair's distance lower bound on every frame
    ``(T, P)`` (:meth:`~beat2g1.retarget.clearance.Clearance.measure`)."""

    qpos: np.ndarray
    iterations: np.ndarray
    failed: np.ndarray
    lock_fallback: np.ndarray
    resolved: np.ndarray
    clearance: ClearanceRows
    bounds: np.ndarray | None = None


class FramePass:
    """The per-frame pass of one model and configuration (module docstring)."""

    def __init__(self, model: mujoco.MjModel, robot: G1, config: RetargetConfig, step: LeanStep,
                 clearance: Clearance | None):
        self.model, self.robot, self.config, self.step, self.clearance = model, robot, config, step, clearance
        self.data = mujoco.MjData(model)
        spec = config.contacts
        lock = np.array([spec.lock_position_cost] * 3 + [spec.lock_orientation_cost] * 3)
        self.lock_costs = np.where(step.tasks.costs > 0, lock, 0.0)
        self.sole_points = robot.sole_points
        self.activation = config.refine.watch if config.refine is not None else 0.05
        self.tolerance = config.clearance.tolerance_m if config.clearance is not None else 0.0

    def __call__(self, problem: ClipProblem, start: np.ndarray) -> PassResult:
        model, data, config, step = self.model, self.data, self.config, self.step
        frames = problem.num_frames
        qpos = np.empty((frames, model.nq))
        iterations = np.zeros(frames, dtype=np.int32)
        failed, fallback, resolved = (np.zeros(frames, dtype=bool) for _ in range(3))
        none = self._no_rows()
        self._prepare(problem)
        data.qpos[:] = start
        self._kinematics()
        grid = np.unique(np.r_[np.arange(0, frames, PASS_STRIDE), frames - 1])
        previous = 0
        for t in grid.tolist():
            cap = config.first_frame_iterations if t == 0 else config.max_iterations
            dt = config.dt * max(t - previous, 1)
            previous = t
            held_tasks = self._held_tasks[t]
            delta = np.zeros(model.nv)
            for it in range(cap):
                if it > 0 and (t > 0 or np.abs(delta[6:]).max() < config.step_tolerance):
                    if not held_tasks:
                        break
                    error = step.errors(data, self._targets[t], held_tasks)
                    if np.all(np.abs(error[problem.held[t, held_tasks]]) < HELD_TOLERANCE):
                        break   # done: the held rows met (and, on frame 0, the last step moved no joint much)
                try:
                    delta, fell_back = self._step(problem, t, none, dt)
                except StepInfeasible:
                    failed[t] = True
                    break
                fallback[t] |= fell_back
                iterations[t] += 1
            qpos[t] = data.qpos
        _interpolate(qpos, grid)
        if self.clearance is None:
            return PassResult(qpos, iterations, failed, fallback, resolved, none)
        rows, bounds = self._check(problem, qpos, iterations, resolved)
        return PassResult(qpos, iterations, failed, fallback, resolved, rows, bounds)

    def _check(self, problem: ClipProblem, qpos: np.ndarray, iterations: np.ndarray, resolved: np.ndarray
               ) -> tuple[ClearanceRows, np.ndarray]:
        """The clearance check of every frame and the steps it asks for (module docstring); updates ``qpos``,
        ``iterations`` and ``resolved`` in place.  Returns the last check's rows and the pairs' lower bounds."""
        clearance, data = self.clearance, self.data
        poses = _poses(qpos, self.robot)
        rows, bounds = clearance.measure(poses)
        for _ in range(RESOLVE_ROUNDS):
            inside = rows.distance < rows.margin - self.tolerance
            redo = np.unique(rows.frame[inside])
            if not redo.size:
                break
            for t in redo.tolist():
                data.qpos[:] = qpos[t]
                self._kinematics()
                mine = rows.frame == t
                try:
                    self._step(problem, t, _select(rows, mine))
                except StepInfeasible:
                    continue
                qpos[t] = data.qpos
                iterations[t] += 1
                resolved[t] = True
            moved = _poses(qpos[redo], self.robot)
            again, lower = clearance.measure(moved, _frames_of(poses, redo), bounds[redo])
            bounds[redo] = lower
            poses.positions[redo], poses.rotations[redo] = moved.positions, moved.rotations
            kept = _select(rows, ~np.isin(rows.frame, redo))
            again = ClearanceRows(redo[again.frame], again.pair, again.distance, again.margin, again.jacobian)
            rows = _merge(kept, again)
        return rows, bounds

    def _step(self, problem: ClipProblem, t: int, clearance: ClearanceRows, dt: float | None = None
              ) -> tuple[np.ndarray, bool]:
        """One step of frame ``t`` from the data's state, moving it there: ``(delta, held rows fell back)``; ``dt``
        is the time since the frame the state came from (default: one frame)."""
        begin = self.data.qpos.copy()
        error, jacobian = self.step.residuals(self.data, self._targets[t])
        delta, fell_back = self._solve(problem, t, begin, clearance, error, jacobian, dt)
        self._move(begin, delta)
        return delta, fell_back

    def project(self, problem: ClipProblem, qpos: np.ndarray, frames: np.ndarray,
                watched: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``qpos`` with each of ``frames`` moved to the nearest configuration (least change of its tangent
        coordinates) that meets the frame's constraints exactly: the held rows, every sole point above its floor
        bound, the joints within their limits, the protected pairs at least their margin apart.  DAQP on the lean
        step's rows (an active-set QP), linearised again until they hold (``PROJECTION_STEPS`` at most).  Returns
        the configurations and, per frame of ``frames``, whether it failed (the QP had no solution).  ``watched``:
        per frame, the protected pairs that may come within their watch distance (default: by their bounding
        spheres)."""
        model, data, step = self.model, self.data, self.step
        out = qpos.copy()
        failed = np.zeros(len(frames), dtype=bool)
        H, c = np.eye(model.nv), np.zeros(model.nv)
        low, high = np.full(model.nv, -INFINITY), np.full(model.nv, INFINITY)
        self._prepare(problem)
        for k, t in enumerate(np.asarray(frames).tolist()):
            data.qpos[:] = qpos[t]
            self._kinematics()
            for _ in range(PROJECTION_STEPS):
                error, jacobian = step.residuals(data, self._targets[t])
                held = problem.held[t]
                low[6:], high[6:] = step.lower - data.qpos[7:], step.upper - data.qpos[7:]
                floor_rows, floor_bounds = self._floor_rows(problem, t, held)
                rows_G, rows_h = [floor_rows], [floor_bounds]
                clearance = self._all_clearance(None if watched is None else watched[k])
                if len(clearance.pair):
                    rows_G.append(-clearance.jacobian)
                    rows_h.append(clearance.distance - clearance.margin)
                G, h = np.concatenate(rows_G), np.concatenate(rows_h)
                met = (np.all(np.abs(error[held]) < PROJECTION_TOLERANCE) and np.all(h > -PROJECTION_TOLERANCE)
                       and np.all(low[6:] <= 0.0) and np.all(high[6:] >= 0.0))
                if met:
                    break
                begin = data.qpos.copy()
                try:
                    delta = step.solve(H, c, low, high, (jacobian[held], -error[held]) if held.any() else None,
                                       (G, h))
                except StepInfeasible:
                    failed[k] = True
                    break
                self._move(begin, delta)
            out[t] = data.qpos
        return out, failed

    def _all_clearance(self, pairs: np.ndarray | None) -> ClearanceRows:
        """Exact rows of ``pairs``, or of every protected pair whose bounding spheres come within its watch
        distance, here."""
        if self.clearance is None:
            return self._no_rows()
        c, data = self.clearance, self.data
        if pairs is None:
            pairs = np.flatnonzero(c.sphere_bounds(data.xpos[1:], data.xmat[1:].reshape(-1, 3, 3)) < c.watch)
        return c.frame_rows(self.model, data, pairs)

    # -----------------------------------------------------------------------------------------------------------
    def _prepare(self, problem: ClipProblem) -> None:
        """Per-clip arrays the steps read: targets ``(T, K, 7)`` (wxyz, position), the objective's row costs
        ``(T, K, 6)`` (held rows off it) and each frame's held tasks."""
        self._targets = np.concatenate([problem.target_quat, problem.target_pos], axis=2)
        self._row_costs = problem.costs[None] * ~problem.held
        self._held_tasks = [np.flatnonzero(row).tolist() for row in problem.held.any(axis=2)]

    def _kinematics(self) -> None:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _move(self, begin: np.ndarray, delta: np.ndarray) -> None:
        self.data.qpos[:] = begin
        mujoco.mj_integratePos(self.model, self.data.qpos, delta, 1.0)
        self._kinematics()

    def _no_rows(self) -> ClearanceRows:
        return ClearanceRows(np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros(0),
                             np.zeros((0, self.model.nv)))

    def _solve(self, problem: ClipProblem, t: int, qpos: np.ndarray, clearance: ClearanceRows, error: np.ndarray,
               jacobian: np.ndarray, dt: float | None = None) -> tuple[np.ndarray, bool]:
        """One step of frame ``t`` from ``qpos`` (the data's state, where the tasks' ``error`` and ``jacobian`` were
        computed): ``(delta, held rows fell back)``."""
        step = self.step
        held = problem.held[t]
        low, high = step.bounds(qpos, self.config.dt if dt is None else dt)
        floor_rows, floor_bounds = self._floor_rows(problem, t, held)
        rows_G, rows_h = [floor_rows], [floor_bounds]
        if len(clearance.pair):
            rows_G.append(-clearance.jacobian)
            rows_h.append(clearance.distance - clearance.margin)
        inequality = (np.concatenate(rows_G), np.concatenate(rows_h))
        H, c = step.objective(qpos, error, jacobian, self._row_costs[t], problem.posture_target[t])
        if self._held_tasks[t]:
            equality = (jacobian[held], -error[held])
            try:
                return step.solve(H, c, low, high, equality, inequality), False
            except StepInfeasible:
                costs = np.where(held, self.lock_costs, step.tasks.costs)
                H, c = step.objective(qpos, error, jacobian, costs, problem.posture_target[t])
                return step.solve(H, c, low, high, None, inequality), True
        return step.solve(H, c, low, high, None, inequality), False

    def _floor_rows(self, problem: ClipProblem, t: int, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows and bounds ``-J_z d <= z - floor`` of the sole points of feet not in stance that are within the
        activation distance of their floor."""
        step, data = self.step, self.data
        rows, bounds = [], []
        for f, k in enumerate(problem.feet.tolist()):
            if held[k].all():
                continue                                          # stance: the foot is held flat on the floor
            body = step.tasks.bodies[k]
            rotation = data.xmat[body].reshape(3, 3)
            offsets = self.sole_points[f] @ rotation.T            # (N, 3) world
            height = data.xpos[body, 2] + offsets[:, 2] - problem.floor[t, f]
            near = height < self.activation
            if not near.any():
                continue
            jp, jr = step._jac_pos[k], step._jac_rot[k]
            # z row of J_pos - [r]x J_rot: J_pos[2] + r_y J_rot[0] - r_x J_rot[1].
            jz = jp[2][None] + offsets[near, 1:2] * jr[0][None] - offsets[near, 0:1] * jr[1][None]
            rows.append(-jz)
            bounds.append(height[near])
        if not rows:
            return np.zeros((0, self.model.nv)), np.zeros(0)
        return np.concatenate(rows), np.concatenate(bounds)


def _interpolate(qpos: np.ndarray, grid: np.ndarray) -> None:
    """Fill the frames of ``qpos (T, 36)`` between the solved ``grid`` frames in place: positions and joints
    linearly, the root quaternion by normalised linear interpolation (signs aligned)."""
    frames = np.arange(len(qpos))
    between = np.setdiff1d(frames, grid)
    if not between.size:
        return
    right = np.searchsorted(grid, between)
    a, b = grid[right - 1], grid[right]
    w = ((between - a) / (b - a))[:, None]
    qa, qb = qpos[a], qpos[b]
    out = (1.0 - w) * qa + w * qb
    sign = np.where(np.sum(qa[:, 3:7] * qb[:, 3:7], axis=1) < 0.0, -1.0, 1.0)[:, None]
    quat = (1.0 - w) * qa[:, 3:7] + w * sign * qb[:, 3:7]
    out[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    qpos[between] = out


_FIELDS = ("frame", "pair", "distance", "margin", "jacobian")


def _merge(a: ClearanceRows, b: ClearanceRows) -> ClearanceRows:
    return ClearanceRows(*(np.concatenate([getattr(a, f), getattr(b, f)]) for f in _FIELDS))


def _select(rows: ClearanceRows, mask: np.ndarray) -> ClearanceRows:
    return ClearanceRows(*(getattr(rows, f)[mask] for f in _FIELDS))


def _poses(qpos: np.ndarray, robot: G1) -> BodyPoses:
    return fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=False)


def _frames_of(poses: BodyPoses, frames: np.ndarray) -> BodyPoses:
    return BodyPoses(poses.positions[frames], poses.rotations[frames], None, poses.body_names, poses.asset_sha256)


def lean_step(model: mujoco.MjModel, robot: G1, config: RetargetConfig, bodies: np.ndarray,
              posture_cost: np.ndarray, velocity: np.ndarray) -> LeanStep:
    """The :class:`LeanStep` of a configuration's tasks (MuJoCo body ids ``bodies``)."""
    costs = np.array([[t.position_cost] * 3 + [t.orientation_cost] * 3 for t in config.tasks], dtype=np.float64)
    return LeanStep(model, FrameTasks(np.asarray(bodies), costs, config.task_lm_damping), posture_cost,
                    config.damping, velocity=velocity if config.velocity_limit else None)
