"""Per-clip retargeting report: how well the robot followed the targets, and how it got there."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from beat2g1.motion.jerk import jerk_magnitudes
from beat2g1.retarget.config import CollisionSpec, RetargetConfig
from beat2g1.retarget.geometry import capsule_clearance
from beat2g1.retarget.model import GMR_TOE_OFFSET
from beat2g1.retarget.solver import Solution
from beat2g1.retarget.targets import Targets
from beat2g1.robot import G1, BodyPoses
from beat2g1.smplx import JOINT_NAMES, JointPoses

LIMIT_MARGIN = 1e-3  # rad: a joint this close to a limit "sits at" it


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


def build_report(robot: G1, config: RetargetConfig, targets: Targets, solution: Solution, poses: BodyPoses,
                 q: np.ndarray, fps: float, human: JointPoses) -> RetargetReport:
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
        limb_direction_error_deg=limb_direction_error(robot, poses, human, targets.heading),
    )
