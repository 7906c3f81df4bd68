"""Per-frame inverse kinematics on stock ``mink.solve_ik``, warm-started from the previous frame: the ``gmr`` preset.

Each frame sets every task's target, then, stage by stage, repeats ``solve_ik`` + ``integrate_inplace`` until it
has converged or hits the cap.  GMR's rule stops a stage when its error decreases by less than
``error_decrease``; otherwise a frame has converged when every position-tracked frame is within
``position_tolerance`` of its target, or a solve moves no joint by more than ``step_tolerance``.  Limits are
passed to ``solve_ik`` **by keyword** (GMR passes them positionally into ``safety_break``, which silently drops
its velocity limit).  A QP that has no solution never aborts the clip: the frame keeps the previous
configuration and is counted in ``failed``.  (The default preset solves with :mod:`beat2g1.retarget.framepass`
and :mod:`beat2g1.retarget.refine` instead.)
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from beat2g1.retarget.config import RetargetConfig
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


def fragment_value(name: str, table: tuple[tuple[str, float], ...], default: float) -> float:
    """The value of the first ``(fragment, value)`` of ``table`` whose fragment is in ``name``, else ``default``."""
    return next((value for fragment, value in table if fragment in name), default)


class IKSolver:
    """mink problem for one model and configuration; reusable across clips."""

    def __init__(self, model: mujoco.MjModel, config: RetargetConfig, standing_qpos: np.ndarray):
        self.model, self.config = model, config
        self.standing = standing_qpos.copy()
        self.tasks = [mink.FrameTask(t.body, t.frame_type, position_cost=t.position_cost,
                                     orientation_cost=t.orientation_cost, lm_damping=config.task_lm_damping)
                      for t in config.tasks]
        self.stages = sorted({t.stage for t in config.tasks})
        self.stage_tasks = {s: [k for k, t in enumerate(config.tasks) if t.stage == s] for s in self.stages}
        joints = [model.joint(j).name for j in range(1, model.njnt)]
        self.posture = None
        if config.posture_default > 0 or config.posture_cost:
            cost = np.zeros(model.nv)
            cost[6:] = [fragment_value(n, config.posture_cost, config.posture_default) for n in joints]
            self.posture = mink.PostureTask(model, cost=cost)
            self.posture.set_target(standing_qpos)
        self.limits: list = [mink.ConfigurationLimit(model)]
        if config.velocity_limit:
            velocities = {n: fragment_value(n, config.velocity_limits, 20.0) for n in joints}
            self.limits.append(mink.VelocityLimit(model, velocities))
        self.lower, self.upper = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
        # Position-tracked frames, read straight from MuJoCo's data after each solve.
        tracked = [(k, t) for k, t in enumerate(config.tasks) if t.position_cost > 0]
        self.tracked_tasks = np.array([k for k, _ in tracked], dtype=int)
        self.tracked_bodies = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, t.body)
                                        for _, t in tracked if t.frame_type == "body"], dtype=int)
        self.tracked_sites = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.body)
                                       for _, t in tracked if t.frame_type == "site"], dtype=int)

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
        capped, failed, unreached = (np.zeros(frames, dtype=bool) for _ in range(3))
        for t in range(frames):
            for k in range(count):
                self.tasks[k].set_target(mink.SE3(wxyz_xyz=poses[t, k]))
            cap = cfg.first_frame_iterations if t == 0 else cfg.max_iterations
            try:
                for stage in self.stages:
                    indices = self.stage_tasks[stage]
                    active = [self.tasks[k] for k in indices] + ([self.posture] if self.posture else [])
                    converged, error = False, None
                    if cfg.error_decrease is not None:
                        error = self._stage_error(configuration, indices)
                    for _ in range(cap):
                        velocity = mink.solve_ik(configuration, active, cfg.dt, cfg.solver, damping=cfg.damping,
                                                 safety_break=False, limits=self.limits)
                        configuration.integrate_inplace(velocity, cfg.dt)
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
            unreached[t] = self._position_error(configuration.data, targets.positions[t, bodies_first]) \
                > UNREACHED_DISTANCE
        return Solution(qpos, iterations, capped, failed, unreached, np.zeros(frames, dtype=bool))
