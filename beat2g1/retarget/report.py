"""Per-clip retargeting report: how well the robot followed the targets, and how it got there."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.motion.contact import foot_heights, foot_speeds, sliding_peaks
from beat2g1.motion.jerk import jerk_magnitudes
from beat2g1.motion.spectrum import high_frequency_share
from beat2g1.retarget.config import CollisionSpec, ContactSpec, RetargetConfig
from beat2g1.retarget.contacts import SubjectContacts
from beat2g1.retarget.geometry import capsule_clearance
from beat2g1.retarget.model import GMR_TOE_OFFSET
from beat2g1.retarget.solver import Solution
from beat2g1.retarget.targets import Targets, subject_knee_flexion
from beat2g1.robot import G1, BodyPoses
from beat2g1.smplx import JOINT_NAMES, PARENTS, JointPoses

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
    joints that ever get there); ``min_hand_body_distance`` is the smallest surface distance between the
    hand/wrist capsules and the torso, pelvis, head and thigh capsules (< 0: penetration), and
    ``hand_penetration_frames`` counts frames where it is below 0.  ``limb_direction_error_deg`` is the
    mean angle between the robot's thighs, shins, upper arms and forearms and the subject's: unlike the
    position error it does not depend on how a preset scales its targets, so presets compare on it.
    ``contacts`` holds the contact-preservation figures of :func:`contact_report`.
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
    min_hand_body_distance: float
    hand_penetration_frames: int
    mean_jerk: float
    limb_direction_error_deg: float
    contacts: dict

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
    omega = Rotation.from_matrix(step.reshape(-1, 3, 3)).as_rotvec().reshape(step.shape[:2] + (3,)) * fps
    return float(np.linalg.norm(np.diff(omega, 2, axis=0), axis=-1).mean() * fps**2)


def contact_report(robot: G1, grounded: BodyPoses, q: np.ndarray, contacts: SubjectContacts, human: JointPoses,
                   targets: Targets, fps: float, solution: Solution, spec: ContactSpec | None = None) -> dict:
    """Contact preservation of one clip (per foot lists are ``[left, right]``; heights m, speeds m/s).

    On the subject's planted frames: the robot's lowest sole point height and fastest horizontal sole-point
    speed (p50/p90, both feet pooled); frames where the robot's foot is planted (within
    ``robot_contact_height_m`` and slower than ``robot_contact_speed_m_s``) but the subject's is not;
    the share of frames with a knee within :data:`KNEE_STOP_MARGIN` of its stop; the benchmark's C-Slide
    on the clip; joint jerk of the robot beside the subject's; knee velocity energy above 6 Hz (share) of
    the robot's knee angle beside the subject's knee flexion.  ``grounded`` is the canonical clip's FK.
    """
    spec = spec or ContactSpec()
    planted = contacts.planted
    heights, speeds = foot_heights(grounded.sole_points), foot_speeds(grounded.sole_points, fps)
    robot_planted = (heights <= spec.robot_contact_height_m) & (speeds <= spec.robot_contact_speed_m_s)
    knees = robot.joint_index(["left_knee_joint", "right_knee_joint"])
    at_stop = q[:, knees] - robot.joint_lower[knees] < KNEE_STOP_MARGIN
    peaks = sliding_peaks(grounded.sole_points, fps)
    height_p50, height_p90 = _percentiles(heights[planted])
    speed_p50, speed_p90 = _percentiles(speeds[planted])
    flexion = subject_knee_flexion(human)
    return {
        "floor_m": contacts.floor, "floor_method": contacts.floor_method,
        "subject_planted_frames": planted.sum(axis=0).tolist(),
        "planted_sole_height_p50_m": height_p50, "planted_sole_height_p90_m": height_p90,
        "planted_sole_speed_p50_m_s": speed_p50, "planted_sole_speed_p90_m_s": speed_p90,
        "robot_only_planted_frames": (robot_planted & ~planted).sum(axis=0).tolist(),
        "knee_at_stop_share": at_stop.mean(axis=0).tolist(),
        "c_slide_m_s": float(peaks.mean()) if peaks.size else 0.0,
        "joint_jerk_rad_s3": joint_jerk(q, fps), "subject_joint_jerk_rad_s3": subject_joint_jerk(human, fps),
        "knee_high_frequency_share": [high_frequency_share(q[:, [k]], fps, HIGH_FREQUENCY_CUTOFF_HZ) for k in knees],
        "subject_knee_high_frequency_share": [high_frequency_share(flexion[:, [k]], fps, HIGH_FREQUENCY_CUTOFF_HZ)
                                              for k in range(2)],
        "held_frames": (targets.locked.any(axis=1).sum().item() if targets.locked is not None else 0),
        "lock_fallback_frames": int(solution.lock_fallback.sum()),
    }


#: The contact figures summarised over clips (:func:`contact_summary`): (label, report key, column, scale).
CONTACT_SUMMARY = (
    ("sole h p50 (mm)", "planted_sole_height_p50_m", None, 1000.0),
    ("sole h p90 (mm)", "planted_sole_height_p90_m", None, 1000.0),
    ("sole v p90 (cm/s)", "planted_sole_speed_p90_m_s", None, 100.0),
    ("C-Slide (m/s)", "c_slide_m_s", None, 1.0),
    ("knee stop L (%)", "knee_at_stop_share", 0, 100.0),
    ("knee stop R (%)", "knee_at_stop_share", 1, 100.0),
    ("jerk (rad/s^3)", "joint_jerk_rad_s3", None, 1.0),
    ("subject jerk", "subject_joint_jerk_rad_s3", None, 1.0),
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


def build_report(robot: G1, config: RetargetConfig, targets: Targets, solution: Solution, poses: BodyPoses,
                 q: np.ndarray, fps: float, human: JointPoses, contacts: dict) -> RetargetReport:
    """Report for the final joint trajectory ``q (T, 29)`` with body ``poses`` in the targets' frame."""
    error = np.linalg.norm(tracked_points(robot, poses, config) - targets.positions, axis=-1)
    position_error, seen = {}, set()
    for k, task in enumerate(config.tasks):
        if task.position_cost > 0 and task.body not in seen:
            seen.add(task.body)
            position_error[task.body] = (float(error[:, k].mean()), float(np.percentile(error[:, k], 95)),
                                         float(error[:, k].max()))
    near = (q - robot.joint_lower < LIMIT_MARGIN) | (robot.joint_upper - q < LIMIT_MARGIN)
    at_limit = {name: float(share) for name, share in zip(robot.joint_names, near.mean(axis=0), strict=True) if share}
    spec = config.collision or CollisionSpec()
    clearance = capsule_clearance(robot, poses, spec.moving, spec.obstacles)
    jerks = jerk_magnitudes(poses.positions, fps)
    return RetargetReport(
        preset=config.name, frames=int(q.shape[0]), position_error=position_error,
        iterations_mean=float(solution.iterations.mean()), iterations_max=int(solution.iterations.max()),
        capped_frames=int(solution.capped.sum()), failed_frames=int(solution.failed.sum()),
        unreached_frames=int(solution.unreached.sum()),
        joints_at_limit=at_limit, min_hand_body_distance=float(clearance.min()),
        hand_penetration_frames=int((clearance < 0).sum()), mean_jerk=float(jerks.mean()) if jerks.size else 0.0,
        limb_direction_error_deg=limb_direction_error(robot, poses, human, targets.heading), contacts=contacts,
    )
