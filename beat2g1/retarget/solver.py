"""Per-frame inverse kinematics with mink, warm-started from the previous frame.

Each frame sets every task's target, then repeats ``solve_ik`` + ``integrate_inplace`` until it has
converged or hits the cap.  Convergence (default): every position-tracked frame within
``position_tolerance`` of its target, or a solve that moves no joint by more than ``step_tolerance``
(the limits allow no closer); smooth 30 fps motion usually converges in one solve from the warm
start.  GMR's rule instead: the stage error decreasing by less than ``error_decrease``.  Limits are
passed to ``solve_ik`` **by keyword** (GMR passes them positionally into ``safety_break``, which
silently drops its velocity limit).  A QP that has no solution never
aborts the clip: the frame keeps the previous configuration and is counted in ``failed``.

Held tasks (``Targets.locked``: planted feet) are passed as mink equality ``constraints`` (satisfied exactly
by each step) with ``ContactSpec.lock = "constraint"``, else as heavy tasks (``lock_position_cost``,
``lock_orientation_cost``).  Frame 0, which starts from the standing pose far from its targets, and any
solve whose constrained QP is infeasible (a held foot out of reach within the limits) use the heavy tasks;
the latter are counted in ``lock_fallback``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from beat2g1.retarget.config import RetargetConfig
from beat2g1.retarget.geometry import segment_distance
from beat2g1.retarget.targets import Targets
from beat2g1.rotations import matrix_to_quat_wxyz

#: A frame whose solve ends with some position target farther than this (m) is reported as unreached,
#: whichever rule stopped it (same threshold for every preset, so reports compare).
UNREACHED_DISTANCE = 0.01


@dataclass(frozen=True)
class Solution:
    """IK output: ``qpos (T, nq)``; per frame the solves used, whether the cap stopped it, whether a QP had
    no solution, whether it ended farther than :data:`UNREACHED_DISTANCE` from a position target, and whether
    a held task had to be solved as a heavy task instead of a constraint."""

    qpos: np.ndarray
    iterations: np.ndarray
    capped: np.ndarray
    failed: np.ndarray
    unreached: np.ndarray
    lock_fallback: np.ndarray


def _fragment_value(name: str, table: tuple[tuple[str, float], ...], default: float) -> float:
    return next((value for fragment, value in table if fragment in name), default)


class IKSolver:
    """mink problem for one model and configuration; reusable across clips."""

    def __init__(self, model: mujoco.MjModel, config: RetargetConfig, standing_qpos: np.ndarray):
        self.model, self.config = model, config
        self.standing = standing_qpos.copy()
        self.tasks = [mink.FrameTask(t.body, t.frame_type, position_cost=t.position_cost,
                                     orientation_cost=t.orientation_cost, lm_damping=config.task_lm_damping)
                      for t in config.tasks]
        spec = config.contacts
        self.lock_tasks = [mink.FrameTask(t.body, t.frame_type, position_cost=spec.lock_position_cost,
                                          orientation_cost=spec.lock_orientation_cost,
                                          lm_damping=config.task_lm_damping) if spec else None
                           for t in config.tasks]
        self.exact_locks = spec is not None and spec.lock == "constraint"
        self.stages = sorted({t.stage for t in config.tasks})
        self.stage_tasks = {s: [k for k, t in enumerate(config.tasks) if t.stage == s] for s in self.stages}
        joints = [model.joint(j).name for j in range(1, model.njnt)]
        self.posture = None
        if config.posture_default > 0 or config.posture_cost:
            cost = np.zeros(model.nv)
            cost[6:] = [_fragment_value(n, config.posture_cost, config.posture_default) for n in joints]
            self.knees = np.array([7 + j for j, n in enumerate(joints) if "knee" in n])
            if config.contacts is not None:  # knees pulled towards the subject's (floored) flexion
                cost[self.knees - 1] = config.contacts.knee_posture_cost
            self.posture = mink.PostureTask(model, cost=cost)
            self.posture.set_target(standing_qpos)

        self.limits: list = [mink.ConfigurationLimit(model)]
        if config.velocity_limit:
            velocities = {n: _fragment_value(n, config.velocity_limits, 20.0) for n in joints}
            self.limits.append(mink.VelocityLimit(model, velocities))
        if config.collision is not None:
            spec = config.collision
            self.limits.append(mink.CollisionAvoidanceLimit(
                model, [(list(spec.moving), list(spec.obstacles))], gain=spec.gain,
                minimum_distance_from_collisions=spec.minimum_distance,
                collision_detection_distance=spec.detection_distance))
        self.lower, self.upper = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
        self.pairs = None
        if config.collision is not None:
            spec = config.collision
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in (*spec.moving, *spec.obstacles)]
            moving, obstacles = np.array(ids[:len(spec.moving)]), np.array(ids[len(spec.moving):])
            self.pairs = (np.repeat(moving, obstacles.size), np.tile(obstacles, moving.size))
            capsule = model.geom_type == int(mujoco.mjtGeom.mjGEOM_CAPSULE)
            self.half_length = np.where(capsule, model.geom_size[:, 1], 0.0)
        # Position-tracked frames, read straight from MuJoCo's data after each solve.
        tracked = [(k, t) for k, t in enumerate(config.tasks) if t.position_cost > 0]
        self.tracked_tasks = np.array([k for k, _ in tracked], dtype=int)
        self.tracked_bodies = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, t.body)
                                        for _, t in tracked if t.frame_type == "body"], dtype=int)
        self.tracked_sites = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.body)
                                       for _, t in tracked if t.frame_type == "site"], dtype=int)

    def _clearance(self, data: mujoco.MjData) -> float:
        """Smallest surface distance (m) between the protected capsule pairs, exact (segment distance)."""
        a, b = self.pairs
        axis = data.geom_xmat.reshape(-1, 3, 3)[:, :, 2] * self.half_length[:, None]
        pos = data.geom_xpos
        distance = segment_distance(pos[a] + axis[a], pos[a] - axis[a], pos[b] + axis[b], pos[b] - axis[b])
        return float((distance - self.model.geom_size[a, 0] - self.model.geom_size[b, 0]).min())

    def _solve(self, configuration: mink.Configuration, tasks: list, clearance: float,
               held: list) -> tuple[np.ndarray, float, bool]:
        """One QP step from a configuration whose hand-body ``clearance`` is known; returns the velocity, the new
        clearance and whether the ``held`` tasks fell back to heavy tasks.  With collision protection the step
        is halved (up to 6 times) while it would make the hands penetrate the body, because the collision limit
        is only a linearisation."""
        dt, fallback = self.config.dt, False
        try:
            velocity = mink.solve_ik(configuration, tasks, dt, self.config.solver, damping=self.config.damping,
                                     safety_break=False, limits=self.limits, constraints=held or None)
        except mink.NoSolutionFound:
            if not held:
                raise
            fallback = True
            velocity = mink.solve_ik(configuration, tasks + held, dt, self.config.solver,
                                     damping=self.config.damping, safety_break=False, limits=self.limits)
        if self.pairs is None:
            configuration.integrate_inplace(velocity, dt)
            return velocity, clearance, fallback
        start = configuration.q.copy()
        for _ in range(7):
            configuration.integrate_inplace(velocity, dt)
            after = self._clearance(configuration.data)
            if after >= min(0.0, clearance):
                return velocity, after, fallback
            configuration.update(start)
            velocity = velocity * 0.5
        return np.zeros_like(velocity), clearance, fallback

    def _position_error(self, data: mujoco.MjData, targets: np.ndarray) -> float:
        """Largest distance (m) between a position-tracked frame and its target ``(K, 3)``."""
        points = np.concatenate([data.xpos[self.tracked_bodies], data.site_xpos[self.tracked_sites]])
        return float(np.linalg.norm(points - targets, axis=1).max()) if points.size else 0.0

    def _stage_error(self, configuration: mink.Configuration, indices: list[int]) -> float:
        return float(np.linalg.norm(np.concatenate([self.tasks[k].compute_error(configuration) for k in indices])))

    def solve(self, targets: Targets) -> Solution:
        """Track ``targets`` frame by frame; frame 0 starts from the standing pose at the pelvis target."""
        cfg = self.config
        frames, count = targets.positions.shape[:2]
        bodies_first = np.concatenate([  # targets in the order _position_error reads MuJoCo's data
            [k for k in self.tracked_tasks if cfg.tasks[k].frame_type == "body"],
            [k for k in self.tracked_tasks if cfg.tasks[k].frame_type == "site"]]).astype(int)
        quats = matrix_to_quat_wxyz(targets.rotations)
        poses = np.concatenate([quats, targets.positions], axis=-1)  # (T, K, 7) wxyz_xyz
        q0 = self.standing.copy()
        pelvis = next(k for k, t in enumerate(cfg.tasks) if t.body == "pelvis")
        q0[:3], q0[3:7] = targets.positions[0, pelvis], quats[0, pelvis]
        q0[7:] = np.clip(q0[7:], self.lower, self.upper)
        configuration = mink.Configuration(self.model, q0)
        qpos = np.empty((frames, self.model.nq))
        iterations = np.zeros(frames, dtype=np.int32)
        capped = np.zeros(frames, dtype=bool)
        failed = np.zeros(frames, dtype=bool)
        unreached = np.zeros(frames, dtype=bool)
        lock_fallback = np.zeros(frames, dtype=bool)
        locked = targets.locked if targets.locked is not None else np.zeros((frames, count), dtype=bool)
        if locked.any() and self.lock_tasks[0] is None:
            raise ValueError("Targets.locked: held tasks need RetargetConfig.contacts (a ContactSpec)")
        clearance = self._clearance(configuration.data) if self.pairs is not None else np.inf
        posture_target = self.standing.copy()
        for t in range(frames):
            if targets.knees is not None and self.posture is not None:
                posture_target[self.knees] = targets.knees[t]
                self.posture.set_target(posture_target)

            for k in range(count):
                task = self.lock_tasks[k] if locked[t, k] else self.tasks[k]
                task.set_target(mink.SE3(wxyz_xyz=poses[t, k]))
            cap = cfg.first_frame_iterations if t == 0 else cfg.max_iterations
            try:
                for stage in self.stages:
                    indices = self.stage_tasks[stage]
                    active = [self.tasks[k] for k in indices if not locked[t, k]]
                    held = [self.lock_tasks[k] for k in indices if locked[t, k]]
                    if not self.exact_locks or t == 0:
                        active, held = active + held, []
                    active += [self.posture] if self.posture else []
                    converged, error = False, None
                    if cfg.error_decrease is not None:
                        error = self._stage_error(configuration, indices)
                    for _ in range(cap):
                        velocity, clearance, fell_back = self._solve(configuration, active, clearance, held)
                        lock_fallback[t] |= fell_back
                        iterations[t] += 1
                        if cfg.error_decrease is not None:
                            new_error = self._stage_error(configuration, indices)
                            converged, error = error - new_error < cfg.error_decrease, new_error
                        else:
                            converged = (np.abs(velocity[6:]).max() * cfg.dt < cfg.step_tolerance
                                         or self._position_error(configuration.data, targets.positions[t, bodies_first])
                                         < cfg.position_tolerance)
                        if converged:
                            break
                    capped[t] |= not converged
            except mink.NoSolutionFound:
                failed[t] = True
            qpos[t] = configuration.q
            error = self._position_error(configuration.data, targets.positions[t, bodies_first])
            unreached[t] = error > UNREACHED_DISTANCE
        return Solution(qpos, iterations, capped, failed, unreached, lock_fallback)
