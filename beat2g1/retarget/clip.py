"""Retargeting one clip: SMPL-X FK -> subject contacts -> targets and the feet's plan -> IK -> canonical G1 motion.

The default preset solves the clip's :class:`~beat2g1.retarget.problem.ClipProblem` with the lean per-frame pass
(:mod:`beat2g1.retarget.framepass`) and the whole-clip refinement (:mod:`beat2g1.retarget.refine`), plans a
centre-of-mass path whose ZMP stays in the planted feet and refines again to carry it (:mod:`beat2g1.retarget.balance`,
in rounds, each planned on the last result), then measures
every protected hull pair that may be inside its margin on the refined clip, for the report.  The ``gmr`` preset
runs GMR's stages on stock ``mink.solve_ik`` (:mod:`beat2g1.retarget.solver`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.signal import butter, filtfilt

from beat2g1.beat2 import Beat2Motion
from beat2g1.errors import ConfigurationError, NonFiniteError
from beat2g1.motion import Canonicalization, RobotMotion, canonicalize
from beat2g1.retarget.balance import BalancePlan, plan_robot_balance
from beat2g1.retarget.clearance import Clearance, ClearanceRows
from beat2g1.retarget.config import ContactSpec, RetargetConfig, default_config
from beat2g1.retarget.contacts import POINT_JOINTS, SubjectContacts, detect_contacts
from beat2g1.retarget.framepass import FramePass, lean_step
from beat2g1.retarget.model import ik_model
from beat2g1.retarget.problem import ClipProblem
from beat2g1.retarget.refine import Refiner, RefineReport, meet_held_rows
from beat2g1.retarget.report import RetargetReport, build_report, contact_report, tracked_points
from beat2g1.retarget.se3 import frame_error
from beat2g1.retarget.solver import UNREACHED_DISTANCE, IKSolver, Solution, fragment_value
from beat2g1.retarget.targets import RobotSegments, Targets, gmr_targets, segment_targets
from beat2g1.robot import G1, BodyPoses, fk, load_g1
from beat2g1.robot.collision import hull_model
from beat2g1.rotations import matrix_to_quat_wxyz
from beat2g1.smplx import Y_UP_TO_Z_UP, BodyModel, joint_fk, rest_joints
from beat2g1.smplx.balance import subject_balance

#: m or rad: a held row, sole point or joint off its constraint by more than this after the refinement is projected.
EXACT_TOLERANCE = 1e-5


@dataclass(frozen=True)
class RetargetResult:
    """A retargeted clip: canonical G1 motion (Z-up, soles grounded, initial heading removed), its report, and
    the subject's foot contacts (stored with the clip: ``contacts.to_arrays()``).  ``seconds`` is the time of each
    phase (targets, per-frame IK, refinement, balance, checks, report; not stored: it differs from run to run)."""

    motion: RobotMotion
    report: RetargetReport
    canonicalization: Canonicalization
    contacts: SubjectContacts
    seconds: dict[str, float] = field(default_factory=dict, compare=False)


def _finite(phase: str, *arrays: np.ndarray) -> None:
    """A :class:`~beat2g1.errors.NonFiniteError` naming ``phase`` and the first frames where an array is not finite
    (from non-finite input, or a numerical failure): drivers quarantine the clip and go on."""
    for array in arrays:
        bad = ~np.isfinite(array.reshape(len(array), -1)).all(axis=1)
        if bad.any():
            frames = np.flatnonzero(bad)
            raise NonFiniteError(f"non-finite values after the retargeting's {phase} on {frames.size} frames "
                                 f"(first {frames[:5].tolist()}); check the clip's SMPL-X parameters for NaN/inf")


def subject_floor(model: BodyModel, betas: np.ndarray) -> float:
    """Height (Z-up model frame) of the subject's lowest rest-pose vertex for ``betas``: its floor."""
    n = min(len(betas), model.num_betas)
    heights = model.v_template[:, 1] + model.shapedirs[:, 1, :n] @ np.asarray(betas[:n], dtype=np.float64)
    return float(heights.min())  # Y-up height becomes Z-up height unchanged


def _low_pass(signal: np.ndarray, cutoff: float, fps: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth along frames; clips too short to pad are returned as is."""
    b, a = butter(2, cutoff / (fps / 2.0))
    if signal.shape[0] <= 3 * max(len(a), len(b)):
        return signal
    return filtfilt(b, a, signal, axis=0)


class Retargeter:
    """Retargets clips of one subject model with one configuration (reuses the IK problem)."""

    def __init__(self, body_model: BodyModel, config: RetargetConfig | None = None, robot: G1 | None = None):
        self.body_model, self.config, self.robot = body_model, config or default_config(), robot or load_g1()
        config, robot = self.config, self.robot
        self.segments = RobotSegments.of(robot)
        margin = config.clearance.margin_m if config.clearance is not None else 0.01
        # Every preset's report measures the protected pairs on the filter's hulls; the lean solve also keeps them.
        self.clearance = Clearance(robot, margin, config.clearance.activation_m if config.clearance else 0.02)
        if config.solve == "mink":
            self.solver = IKSolver(ik_model(robot, config), config, robot.standing_qpos)
            return
        if config.contacts is None:
            raise ConfigurationError("RetargetConfig.contacts: the lean solve plans the feet from the subject's "
                                     "contacts; give it a ContactSpec (only the mink solve runs without one)")
        model = hull_model(robot)  # the G1 with collidable hulls: the clearance checks run on the IK's own data
        joints = robot.joint_names
        posture = np.zeros(model.nv)
        posture[6:] = [fragment_value(n, config.posture_cost, config.posture_default) for n in joints]
        self.knees = np.array([k for k, n in enumerate(joints) if "knee" in n])
        posture[6 + self.knees] = config.contacts.knee_posture_cost
        self.posture_cost = posture
        self.velocity = np.array([fragment_value(n, config.velocity_limits, 20.0) for n in joints])
        self.bodies = np.array([robot.body_index(t.body) for t in config.tasks])
        kept = self.clearance if config.clearance is not None else None
        step = lean_step(model, robot, config, self.bodies + 1, posture, self.velocity)
        self.frame_pass = FramePass(model, robot, config, step, kept)
        self.refiner = Refiner(robot, config.refine, kept) if config.refine is not None else None
        if config.balance is not None and config.refine is None:
            raise ConfigurationError("RetargetConfig.balance: the balance plan is tracked by the refinement; give the "
                                     "configuration a RefineSpec or set balance=None")
        self.balancers = ({n: Refiner(robot, replace(config.refine, iterations=n), kept)
                           for n in set(config.balance.refine_iterations)} if config.balance is not None else {})
        if config.balance is not None:
            self.carriers = np.concatenate([np.ones(6, dtype=bool), [
                any(fragment in name for fragment in config.balance.carriers) for name in joints]])

    def problem(self, targets: Targets, fps: float) -> ClipProblem:
        """The clip's IK problem from the default targets."""
        config = self.config
        posture_target = np.tile(self.robot.standing_joint_positions, (targets.positions.shape[0], 1))
        posture_target[:, self.knees] = targets.knees
        costs = np.array([[t.position_cost] * 3 + [t.orientation_cost] * 3 for t in config.tasks], dtype=np.float64)
        feet = np.array([next(k for k, t in enumerate(config.tasks) if t.body == f"{side}_ankle_roll_link")
                         for side in ("left", "right")])
        return ClipProblem(
            bodies=self.bodies, costs=costs, lm_damping=config.task_lm_damping, damping=config.damping,
            target_quat=matrix_to_quat_wxyz(targets.rotations), target_pos=targets.positions, held=targets.held,
            posture_cost=self.posture_cost, posture_target=posture_target, feet=feet, floor=targets.floor,
            velocity=self.velocity, fps=fps)

    def __call__(self, motion: Beat2Motion) -> RetargetResult:
        config, robot, fps = self.config, self.robot, float(motion.mocap_frame_rate)
        clock = time.perf_counter()
        seconds: dict[str, float] = {}
        rest = rest_joints(self.body_model, motion.betas)
        human = joint_fk(rest, motion.poses, motion.trans, z_up=True)
        rest = rest @ Y_UP_TO_Z_UP.T
        floor = subject_floor(self.body_model, motion.betas)
        # GMR ignores contacts; they are still detected (default thresholds) so its report compares.
        contacts = detect_contacts(human, rest[POINT_JOINTS, 2] - floor, fps, config.contacts or ContactSpec())
        if config.targets == "gmr":
            targets = gmr_targets(human, motion.betas, config)
        else:
            targets = segment_targets(human, rest, floor, self.segments, config, contacts)
        _finite("targets", targets.positions, targets.rotations)
        seconds["targets"] = time.perf_counter() - clock
        refinement, checked, balance = None, None, None
        subject = subject_balance(self.body_model, motion.betas, human, contacts.planted, contacts.floor, fps)
        if config.solve == "mink":
            clock = time.perf_counter()
            solution = self.solver.solve(targets)
            seconds["ik"] = time.perf_counter() - clock
        else:
            solution, refinement, checked, balance = self._lean(targets, fps, seconds, subject.com_feet_margin_m)
        _finite("IK", solution.qpos)
        clock = time.perf_counter()
        root_pos, quat, q = solution.qpos[:, :3], solution.qpos[:, 3:7], solution.qpos[:, 7:]
        if config.smoothing_cutoff_hz > 0:
            cutoff = config.smoothing_cutoff_hz
            q = np.clip(_low_pass(q, cutoff, fps), robot.joint_lower, robot.joint_upper)
            root_pos = _low_pass(root_pos, cutoff, fps)
            # Make consecutive quaternions agree in sign, filter the components, renormalise.
            flips = np.where(np.sum(quat[1:] * quat[:-1], axis=1) < 0.0, -1.0, 1.0)
            quat = _low_pass(quat * np.concatenate([[1.0], np.cumprod(flips)])[:, None], cutoff, fps)
            quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        poses = fk(root_pos, quat, q, robot)
        if config.targets == "gmr":  # GMR's HEIGHT_ADJUST: lowest body origin (its toe links too) to z = 0
            offset = -float(min(poses.positions[..., 2].min(), tracked_points(robot, poses, config)[..., 2].min()))
            canonical = RobotMotion(root_pos + [0.0, 0.0, offset], quat, q, fps)
            applied = Canonicalization(0.0, np.zeros(3), offset, "lowest body origin (GMR)")
        else:
            canonical, applied = canonicalize(root_pos, quat, q, fps, robot, planted=contacts.planted)
        grounded = fk(canonical.root_pos, canonical.root_quat_wxyz, canonical.q, robot)
        report = build_report(robot, config, targets, solution, poses, q, fps, human,
                              contact_report(robot, grounded, canonical.q, contacts, human, targets, fps, solution,
                                             config.contacts, subject),
                              refinement, self.clearance, checked, balance)
        seconds["report"] = time.perf_counter() - clock
        return RetargetResult(canonical, report, applied, contacts, seconds)

    def _lean(self, targets: Targets, fps: float, seconds: dict[str, float], subject_margin: np.ndarray
              ) -> tuple[Solution, RefineReport | None, ClearanceRows | None, BalancePlan | None]:
        """The per-frame pass, the balance plan, the refinement and the final clearance check (module docstring);
        the check's rows hold every protected pair that may be inside its margin (the others are provably outside
        it).  ``subject_margin (T,)``: the subject's own CoM margin to the hull of its feet (m), for the balance
        plan's lean fallback."""
        clock = time.perf_counter()
        problem = self.problem(targets, fps)
        start = self.robot.standing_qpos.copy()
        start[:3], start[3:7] = problem.target_pos[0, 0], problem.target_quat[0, 0]
        passed = self.frame_pass(problem, start)
        _finite("per-frame pass", passed.qpos)
        seconds["ik"] = time.perf_counter() - clock
        qpos, refinement, checked, balance = passed.qpos, None, None, None
        if self.refiner is not None:
            clock = time.perf_counter()
            reference = _poses(passed.qpos, self.robot)
            known = (reference, passed.bounds) if passed.bounds is not None else None
            qpos, refinement = self.refiner(problem, qpos, passed.clearance, known)
            seconds["refine"] = time.perf_counter() - clock
            if self.config.balance is not None:
                # Planned on the refined clip: its CoM path and multibody ZMP are smooth, so the correction is too
                # (on the per-frame pass's, the CoM task pinned the refined clip to that pass's jitter).
                clock = time.perf_counter()
                stance = problem.held[:, problem.feet].all(axis=2)
                upper = ~np.isin(np.arange(len(self.bodies)), problem.feet)
                for iterations in self.config.balance.refine_iterations:
                    target, plan = plan_robot_balance(self.robot, qpos, stance, fps, self.config.balance,
                                                      subject_margin, balance)
                    done = not np.any(plan.shift - (balance.shift if balance is not None else 0.0))
                    balance = plan
                    if done:   # the ZMP is inside already: nothing to correct
                        break
                    # The body above the feet moves with the shift, so the pelvis, torso and arms keep their
                    # poses relative to each other (the arms' directions: what a gesture is) and the CoM task
                    # takes up the rest.
                    moved = problem.target_pos.copy()
                    moved[:, upper, :2] += plan.shift[:, None]
                    shifted = replace(problem, target_pos=moved, com_target=target,
                                      com_cost=self.config.balance.com_cost, columns=self.carriers)
                    qpos, balanced = self.balancers[iterations](shifted, qpos, None, known)
                    refinement = _combined(refinement, balanced)
                seconds["balance"] = time.perf_counter() - clock
            clock = time.perf_counter()
            qpos, newton, projected, checked = self._exact(problem, qpos, reference, passed.bounds)
            refinement = replace(refinement, newton_frames=newton, projected_frames=projected)
            seconds["checks"] = time.perf_counter() - clock
        poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], self.robot, sole_points=False)
        tracked = np.array([t.position_cost > 0 for t in self.config.tasks])
        error = np.linalg.norm(poses.positions[:, self.bodies[tracked]] - problem.target_pos[:, tracked], axis=-1)
        frames = len(qpos)
        return Solution(qpos, passed.iterations, np.zeros(frames, dtype=bool), passed.failed,
                        error.max(axis=1) > UNREACHED_DISTANCE, passed.lock_fallback), refinement, checked, balance


    def _exact(self, problem: ClipProblem, qpos: np.ndarray, reference: BodyPoses, bounds: np.ndarray | None
               ) -> tuple[np.ndarray, int, int, ClearanceRows | None]:
        """``qpos`` with every constraint met exactly: frames whose held rows miss by more than ``EXACT_TOLERANCE``
        take Newton steps onto them (:func:`~beat2g1.retarget.refine.meet_held_rows`); frames that still miss a
        constraint (a held row, a sole point below its floor bound, a joint beyond its limit, a protected pair
        inside its margin less the tolerance) are projected onto all of them (:meth:`FramePass.project`).  Returns
        the configurations, how many frames took Newton steps and how many were projected, and the clearance rows
        of every pair within its margin at the result."""
        held_missed = self._violations(problem, qpos, held_only=True)
        qpos, _ = meet_held_rows(self.robot, problem, qpos, np.flatnonzero(held_missed), EXACT_TOLERANCE)
        poses = _poses(qpos, self.robot)
        bad = self._violations(problem, qpos)
        checked, near = None, None
        if self.config.clearance is not None:
            checked, lower = self.clearance.measure(poses, reference, bounds, slack=0.0)
            bad[checked.frame[checked.distance < checked.margin - self.config.clearance.tolerance_m]] = True
            near = lower < self.clearance.watch   # the pairs a projection watches
        frames = np.flatnonzero(bad)
        if frames.size:
            watched = None if near is None else [np.flatnonzero(row) for row in near[frames]]
            qpos, _ = self.frame_pass.project(problem, qpos, frames, watched)
            if checked is not None:   # measure the projected frames again
                again, _ = self.clearance.measure(_poses(qpos[frames], self.robot), _frames_of(poses, frames),
                                                  lower[frames], slack=0.0)
                keep = ~np.isin(checked.frame, frames)
                checked = ClearanceRows(*(np.concatenate([getattr(checked, f)[keep], value]) for f, value in (
                    ("frame", frames[again.frame]), ("pair", again.pair), ("distance", again.distance),
                    ("margin", again.margin), ("jacobian", again.jacobian))))
        return qpos, int(held_missed.sum()), int(frames.size), checked

    def _violations(self, problem: ClipProblem, qpos: np.ndarray, held_only: bool = False) -> np.ndarray:
        """``(T,)`` frames missing a held row by more than ``EXACT_TOLERANCE`` (and, unless ``held_only``, with a
        sole point below its floor bound or a joint beyond its limit)."""
        poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], self.robot, sole_points=not held_only)
        rotation = poses.rotations[:, self.bodies]
        error = frame_error(matrix_to_quat_wxyz(rotation), poses.positions[:, self.bodies], problem.target_quat,
                            problem.target_pos, rotation)
        bad = (np.abs(np.where(problem.held, error, 0.0)) > EXACT_TOLERANCE).any(axis=(1, 2))
        if held_only:
            return bad
        bad |= (poses.sole_points[..., 2] < problem.floor[:, :, None] - EXACT_TOLERANCE).any(axis=(1, 2))
        q = qpos[:, 7:]
        return bad | ((q < self.robot.joint_lower) | (q > self.robot.joint_upper)).any(axis=1)


def _combined(first: RefineReport, second: RefineReport) -> RefineReport:
    """The report of two refinements in turn: their work added, the second's rows and held residual, each window
    that fell back named once."""
    return replace(second, iterations=first.iterations + second.iterations,
                   factorisations=first.factorisations + second.factorisations,
                   fallback_windows=tuple(dict.fromkeys(first.fallback_windows + second.fallback_windows)))


def _poses(qpos: np.ndarray, robot: G1) -> BodyPoses:
    return fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=False)


def _frames_of(poses: BodyPoses, frames: np.ndarray) -> BodyPoses:
    return BodyPoses(poses.positions[frames], poses.rotations[frames], None, poses.body_names, poses.asset_sha256)
