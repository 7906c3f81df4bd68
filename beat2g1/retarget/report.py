"""Per-clip retargeting report: how well the robot followed the targets, and how it got there."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from beat2g1.motion.contact import foot_heights, foot_speeds, sliding_peaks
from beat2g1.motion.jerk import jerk_magnitudes
from beat2g1.motion.spectrum import high_frequency_share
from beat2g1.retarget.balance import BalancePlan
from beat2g1.retarget.clearance import Clearance, ClearanceRows
from beat2g1.retarget.config import ContactSpec, RetargetConfig
from beat2g1.retarget.contacts import POINT_JOINTS, SubjectContacts
from beat2g1.retarget.model import GMR_TOE_OFFSET
from beat2g1.retarget.plan import PHASES, STANCE
from beat2g1.retarget.refine import RefineReport
from beat2g1.retarget.solver import Solution
from beat2g1.retarget.targets import Targets, subject_knee_flexion
from beat2g1.robot import G1, BodyPoses
from beat2g1.rotations import matrix_to_quat_wxyz, so3_log
from beat2g1.smplx import JOINT_NAMES, PARENTS, JointPoses
from beat2g1.smplx.balance import SubjectBalance

LIMIT_MARGIN = 1e-3  # rad: a joint this close to a limit "sits at" it
KNEE_STOP_MARGIN = 0.02  # rad: a knee this close to its hyperextension stop "sits on" it (about 1 degree)
HIGH_FREQUENCY_CUTOFF_HZ = 6.0  # the high-frequency filter's default cutoff (filters/defaults.toml)
BODY_JOINTS = np.arange(1, 22)  # SMPL-X body joints (no root, jaw, eyes or fingers)


@dataclass(frozen=True)
class RetargetReport:
    """Figures for one clip (metres, radians, counts).

    ``position_error`` maps each position-tracked body to ``(mean, 95th percentile, max)`` distance to
    its target over the frames;
    ``joints_at_limit`` maps joints to the share of frames within ``LIMIT_MARGIN`` of a limit (only
    joints that ever get there); ``min_clearance_m`` is the smallest signed distance between the protected pairs'
    hulls (:mod:`beat2g1.retarget.clearance`: the self-collision filter's geometry; < 0: penetration; None when no
    pair came within the clearance margin), and ``penetration_frames`` counts frames where it is below 0;
    ``target_error_mean_reached_m`` and ``target_error_p95_reached_m`` are the mean and 95th percentile of the
    position error over the frames not counted as unreached, pooled over the position-tracked bodies;
    ``refinement`` is the whole-clip refinement's
    :class:`~beat2g1.retarget.refine.RefineReport` (None for a preset without one).  ``limb_direction_error_deg`` is the
    mean angle between the robot's thighs, shins, upper arms and forearms and the subject's: unlike the
    position error it does not depend on how a preset scales its targets, so presets compare on it.
    ``contacts`` holds the contact-preservation figures of :func:`contact_report`; ``balance`` what the balance
    plan did and cost (:func:`balance_report`; None for a preset without one).
    """

    preset: str
    frames: int
    position_error: dict[str, tuple[float, float, float]]
    iterations_mean: float
    iterations_max: int
    capped_frames: int
    failed_frames: int
    unreached_frames: int
    joints_at_limit: dict[str, float]
    min_clearance_m: float | None
    penetration_frames: int
    mean_jerk: float
    limb_direction_error_deg: float
    target_error_p95_reached_m: float | None
    contacts: dict
    target_error_mean_reached_m: float | None = None
    refinement: dict | None = None
    balance: dict | None = None

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def mean_position_error(self) -> float:
        return float(np.mean([mean for mean, _, _ in self.position_error.values()]))


def tracked_points(robot: G1, poses: BodyPoses, config: RetargetConfig) -> np.ndarray:
    """``(T, K, 3)`` world positions of each task's frame (body origin, or GMR's toe site)."""
    columns = []
    for task in config.tasks:
        if task.frame_type == "site":
            body = robot.body_index(f"{task.body.split('_')[0]}_ankle_roll_link")
            columns.append(poses.positions[:, body] + poses.rotations[:, body] @ np.asarray(GMR_TOE_OFFSET))
        else:
            columns.append(poses.positions[:, robot.body_index(task.body)])
    return np.stack(columns, axis=1)


#: (robot body from, robot body to, SMPL-X joint from, SMPL-X joint to) per limb segment, both sides.
LIMBS = tuple((f"{s}_{a}", f"{s}_{b}", f"{s}_{c}", f"{s}_{d}") for s in ("left", "right") for a, b, c, d in (
    ("hip_roll_link", "knee_link", "hip", "knee"), ("knee_link", "ankle_roll_link", "knee", "ankle"),
    ("shoulder_roll_link", "elbow_link", "shoulder", "elbow"), ("elbow_link", "wrist_yaw_link", "elbow", "wrist")))


def limb_direction_error(robot: G1, poses: BodyPoses, human: JointPoses, heading: np.ndarray) -> float:
    """Mean angle (deg) between robot limb segments and the subject's bones (rotated by ``heading``)."""
    angles = []
    for a, b, c, d in LIMBS:
        mine = poses.position(b) - poses.position(a)
        theirs = (human.positions[:, JOINT_NAMES.index(d)] - human.positions[:, JOINT_NAMES.index(c)]) @ heading.T
        cos = np.einsum("ij,ij->i", mine, theirs) / (np.linalg.norm(mine, axis=1) * np.linalg.norm(theirs, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return float(np.mean(angles))


def _p99(values: np.ndarray) -> float:
    return float(np.percentile(values, 99)) if values.size else 0.0


def _percentiles(values: np.ndarray) -> tuple[float | None, float | None]:
    return (float(np.percentile(values, 50)), float(np.percentile(values, 90))) if values.size else (None, None)


def joint_jerk(q: np.ndarray, fps: float) -> float:
    """Mean ``|q_{t+3} - 3 q_{t+2} + 3 q_{t+1} - q_t| fps^3`` over joints and frames (rad/s^3); 0 below 4 frames."""
    return float(np.abs(np.diff(q, 3, axis=0)).mean() * fps**3) if q.shape[0] >= 4 else 0.0


def subject_joint_jerk(human: JointPoses, fps: float) -> float:
    """The subject's joint-angle jerk (rad/s^3), comparable with :func:`joint_jerk` of a hinge: per body joint
    the local angular velocity ``w_t = log(L_t^T L_{t+1}) fps`` (``L`` = rotation relative to the parent),
    then ``|w_{t+2} - 2 w_{t+1} + w_t| fps^2``, averaged over joints and frames."""
    if human.positions.shape[0] < 4:
        return 0.0
    G = human.rotations[:, BODY_JOINTS]
    local = np.swapaxes(human.rotations[:, PARENTS[BODY_JOINTS]], -1, -2) @ G
    step = np.swapaxes(local[:-1], -1, -2) @ local[1:]
    omega = so3_log(matrix_to_quat_wxyz(step)) * fps
    return float(np.linalg.norm(np.diff(omega, 2, axis=0), axis=-1).mean() * fps**2)


def subject_points(human: JointPoses, contacts: SubjectContacts) -> np.ndarray:
    """``(T, 2, 2, 3)`` the subject's heel and toe joints per foot as sole points for the contact detector: their
    horizontal positions and their heights above their planted height (:class:`SubjectContacts.clearance`)."""
    points = human.positions[:, POINT_JOINTS].copy()
    points[..., 2] = contacts.clearance
    return points.reshape(-1, 2, 2, 3)


def contact_report(robot: G1, grounded: BodyPoses, q: np.ndarray, contacts: SubjectContacts, human: JointPoses,
                   targets: Targets, fps: float, solution: Solution, spec: ContactSpec | None = None,
                   balance: SubjectBalance | None = None) -> dict:
    """Contact preservation of one clip (per foot lists are ``[left, right]``; heights m, speeds m/s).

    On the subject's planted frames: the robot's lowest sole point height and fastest horizontal sole-point
    speed (p50/p90, both feet pooled), and the subject's own lowest heel/toe joint height above its planted height
    there (p90: the detector's hold band admits lift-off and touch-down frames); frames where the robot's foot is
    planted (within
    ``robot_contact_height_m`` and slower than ``robot_contact_speed_m_s``) but the subject's is not;
    the share of frames with a knee within :data:`KNEE_STOP_MARGIN` of its stop; the benchmark's C-Slide
    on the clip, the same without the first and last frame of each contact interval (``c_slide_interior_m_s``,
    where a central difference straddles touch-down or lift-off) and the subject's own C-Slide with the same
    detector on its heel and toe joints (:func:`subject_points`); the lowest sole point over the clip; joint
    jerk of the robot beside the subject's; knee velocity energy above 6 Hz (share) of the robot's knee angle
    beside the subject's knee flexion, and their difference; the 99th percentile of the robot's body jerk beside
    that of the subject's 21 body joints (the smoothness filter's and the paper's jerk, :mod:`beat2g1.motion.jerk`);
    the subject's own CoM and ZMP outside shares (``balance``, :mod:`beat2g1.smplx.balance`); and the feet's plan
    (frames per phase, steps, taps).  ``grounded`` is the canonical clip's FK.
    """
    spec = spec or ContactSpec()
    planted = contacts.planted
    heights, speeds = foot_heights(grounded.sole_points), foot_speeds(grounded.sole_points, fps)
    robot_planted = (heights <= spec.robot_contact_height_m) & (speeds <= spec.robot_contact_speed_m_s)
    knees = robot.joint_index(["left_knee_joint", "right_knee_joint"])
    at_stop = q[:, knees] - robot.joint_lower[knees] < KNEE_STOP_MARGIN
    peaks = sliding_peaks(grounded.sole_points, fps)
    interior = sliding_peaks(grounded.sole_points, fps, trim_frames=1)
    subject_peaks = sliding_peaks(subject_points(human, contacts), fps)
    height_p50, height_p90 = _percentiles(heights[planted])
    speed_p50, speed_p90 = _percentiles(speeds[planted])
    flexion = subject_knee_flexion(human)
    robot_hf = [high_frequency_share(q[:, [k]], fps, HIGH_FREQUENCY_CUTOFF_HZ) for k in knees]
    subject_hf = [high_frequency_share(flexion[:, [k]], fps, HIGH_FREQUENCY_CUTOFF_HZ) for k in range(2)]
    plans = targets.plans
    return {
        "floor_m": contacts.floor, "floor_method": contacts.floor_method,
        "subject_planted_frames": planted.sum(axis=0).tolist(),
        "planted_sole_height_p50_m": height_p50, "planted_sole_height_p90_m": height_p90,
        "planted_sole_speed_p50_m_s": speed_p50, "planted_sole_speed_p90_m_s": speed_p90,
        "subject_planted_sole_height_p90_m": _percentiles(
            contacts.clearance.reshape(-1, 2, 2).min(axis=2)[planted])[1],
        "robot_only_planted_frames": (robot_planted & ~planted).sum(axis=0).tolist(),
        "knee_at_stop_share": at_stop.mean(axis=0).tolist(),
        "c_slide_m_s": float(peaks.mean()) if peaks.size else 0.0,
        "c_slide_interior_m_s": float(interior.mean()) if interior.size else 0.0,
        "subject_c_slide_m_s": float(subject_peaks.mean()) if subject_peaks.size else 0.0,
        "min_sole_height_m": float(grounded.sole_points[..., 2].min()),
        "joint_jerk_rad_s3": joint_jerk(q, fps), "subject_joint_jerk_rad_s3": subject_joint_jerk(human, fps),
        "knee_high_frequency_share": robot_hf, "subject_knee_high_frequency_share": subject_hf,
        "body_jerk_p99_m_s3": _p99(jerk_magnitudes(grounded.positions, fps)),
        "subject_body_jerk_p99_m_s3": _p99(jerk_magnitudes(human.positions[:, BODY_JOINTS], fps)),
        "subject_com_outside_share": None if balance is None else balance.com_outside_share,
        "subject_zmp_outside_share": None if balance is None else balance.zmp_outside_share,
        "knee_high_frequency_excess": [r - h for r, h in zip(robot_hf, subject_hf, strict=True)],
        "held_frames": int(np.stack([p.phase == STANCE for p in plans]).any(axis=0).sum()) if plans else 0,
        "steps": [len(p.steps) for p in plans], "taps": [p.taps for p in plans],
        "phase_frames": {name: [int((p.phase == code).sum()) for p in plans] for code, name in enumerate(PHASES)}
        if plans else {},
        "lock_fallback_frames": int(solution.lock_fallback.sum()),
    }


#: The contact figures summarised over clips (:func:`contact_summary`): (label, report key, column, scale).
CONTACT_SUMMARY = (
    ("sole h p50 (mm)", "planted_sole_height_p50_m", None, 1000.0),
    ("sole h p90 (mm)", "planted_sole_height_p90_m", None, 1000.0),
    ("sole v p90 (cm/s)", "planted_sole_speed_p90_m_s", None, 100.0),
    ("C-Slide (m/s)", "c_slide_m_s", None, 1.0),
    ("C-Slide inside (m/s)", "c_slide_interior_m_s", None, 1.0),
    ("subject C-Slide", "subject_c_slide_m_s", None, 1.0),
    ("knee stop L (%)", "knee_at_stop_share", 0, 100.0),
    ("knee stop R (%)", "knee_at_stop_share", 1, 100.0),
    ("jerk (rad/s^3)", "joint_jerk_rad_s3", None, 1.0),
    ("subject jerk", "subject_joint_jerk_rad_s3", None, 1.0),
    ("body jerk p99", "body_jerk_p99_m_s3", None, 1.0),
    ("subject p99", "subject_body_jerk_p99_m_s3", None, 1.0),
    ("knee HF L", "knee_high_frequency_share", 0, 1.0),
    ("knee HF R", "knee_high_frequency_share", 1, 1.0),
    ("subject knee HF L", "subject_knee_high_frequency_share", 0, 1.0),
    ("subject knee HF R", "subject_knee_high_frequency_share", 1, 1.0),
)


def contact_summary(contacts: list[dict], frames: list[int]) -> dict[str, float | None]:
    """Frame-weighted means over clips of the :data:`CONTACT_SUMMARY` figures (a clip where a figure is
    undefined, e.g. no planted frame, is left out of that figure; None if no clip has it)."""
    out = {}
    for label, key, column, scale in CONTACT_SUMMARY:
        pairs = [(c[key] if column is None else c[key][column], n) for c, n in zip(contacts, frames, strict=True)]
        pairs = [(v, n) for v, n in pairs if v is not None]
        out[label] = scale * float(np.average([v for v, _ in pairs], weights=[n for _, n in pairs])) if pairs \
            else None
    return out


def balance_report(robot: G1, config: RetargetConfig, targets: Targets, poses: BodyPoses, plan: BalancePlan
                   ) -> dict:
    """What balancing cost, in the targets' frame: the pelvis's distance from its target (``pelvis_deviation_m``:
    p50, p95, max), the change of the torso's lean (angle of its z axis from the vertical, robot minus target;
    ``torso_lean_change_deg``: p50, p95, max of its magnitude), the mean position error of the arms' tasks
    (``upper_body_error_m``); and the plan itself (:class:`~beat2g1.retarget.balance.BalancePlan`, its shift's
    largest magnitude in m)."""
    bodies = [t.body for t in config.tasks]
    pelvis, torso = bodies.index("pelvis"), bodies.index("torso_link")
    deviation = np.linalg.norm(poses.positions[:, robot.body_index("pelvis")] - targets.positions[:, pelvis], axis=1)
    lean = np.degrees(np.arccos(np.clip(poses.rotations[:, robot.body_index("torso_link"), 2, 2], -1.0, 1.0))
                      - np.arccos(np.clip(targets.rotations[:, torso, 2, 2], -1.0, 1.0)))
    arms = [k for k, t in enumerate(config.tasks) if ("elbow" in t.body or "wrist" in t.body) and t.position_cost > 0]
    arm_error = np.linalg.norm(tracked_points(robot, poses, config)[:, arms] - targets.positions[:, arms], axis=-1)

    def spread(values: np.ndarray) -> tuple[float, float, float]:
        return (float(np.percentile(values, 50)), float(np.percentile(values, 95)), float(values.max()))

    return {"pelvis_deviation_m": spread(deviation), "torso_lean_change_deg": spread(np.abs(lean)),
            "upper_body_error_m": float(arm_error.mean()),
            "shift_max_m": float(np.linalg.norm(plan.shift, axis=1).max(initial=0.0)),
            "constrained_frames": plan.constrained_frames, "worst_violation_m": plan.worst_violation_m,
            "infeasible_frames": plan.infeasible_frames, "lean_frames": plan.lean_frames,
            "reach_frames": plan.reach_frames,
            "left_frames": plan.lean_frames + plan.reach_frames + plan.infeasible_frames,
            "fallbacks": list(plan.fallbacks)}


def build_report(robot: G1, config: RetargetConfig, targets: Targets, solution: Solution, poses: BodyPoses,
                 q: np.ndarray, fps: float, human: JointPoses, contacts: dict, refinement: RefineReport | None,
                 clearance: Clearance, checked: ClearanceRows | None = None, balance: BalancePlan | None = None
                 ) -> RetargetReport:
    """Report for the final joint trajectory ``q (T, 29)`` with body ``poses`` in the targets' frame; ``checked``:
    the solve's own final clearance check of these poses (every pair that may be inside its margin), else the
    pairs are measured here."""
    error = np.linalg.norm(tracked_points(robot, poses, config) - targets.positions, axis=-1)
    position_error, seen, tracked = {}, set(), []
    for k, task in enumerate(config.tasks):
        if task.position_cost > 0 and task.body not in seen:
            seen.add(task.body)
            tracked.append(k)
            position_error[task.body] = (float(error[:, k].mean()), float(np.percentile(error[:, k], 95)),
                                         float(error[:, k].max()))
    reached = error[~solution.unreached][:, tracked]
    near = (q - robot.joint_lower < LIMIT_MARGIN) | (robot.joint_upper - q < LIMIT_MARGIN)
    at_limit = {name: float(share) for name, share in zip(robot.joint_names, near.mean(axis=0), strict=True) if share}
    checked = checked if checked is not None else clearance.measure(poses, slack=0.0)[0]
    distance = checked.distance
    penetrating = np.unique(checked.frame[distance < 0.0]).size
    jerks = jerk_magnitudes(poses.positions, fps)
    return RetargetReport(
        preset=config.name, frames=int(q.shape[0]), position_error=position_error,
        iterations_mean=float(solution.iterations.mean()), iterations_max=int(solution.iterations.max()),
        capped_frames=int(solution.capped.sum()), failed_frames=int(solution.failed.sum()),
        unreached_frames=int(solution.unreached.sum()),
        joints_at_limit=at_limit, min_clearance_m=float(distance.min()) if distance.size else None,
        penetration_frames=int(penetrating), mean_jerk=float(jerks.mean()) if jerks.size else 0.0,
        limb_direction_error_deg=limb_direction_error(robot, poses, human, targets.heading),
        target_error_p95_reached_m=float(np.percentile(reached, 95)) if reached.size else None,
        contacts=contacts, refinement=asdict(refinement) if refinement is not None else None,
        target_error_mean_reached_m=float(reached.mean()) if reached.size else None,
        balance=balance_report(robot, config, targets, poses, balance) if balance is not None else None,
    )
