"""Retargeting one BEAT2 clip: SMPL-X FK -> subject contacts -> targets -> IK -> smoothing -> canonical G1 motion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from beat2g1.beat2 import Beat2Motion
from beat2g1.motion import Canonicalization, RobotMotion, canonicalize
from beat2g1.retarget.config import ContactSpec, RetargetConfig, default_config
from beat2g1.retarget.contacts import POINT_JOINTS, SubjectContacts, detect_contacts
from beat2g1.retarget.model import ik_model
from beat2g1.retarget.report import RetargetReport, build_report, contact_report, tracked_points
from beat2g1.retarget.solver import IKSolver
from beat2g1.retarget.targets import RobotSegments, gmr_targets, segment_targets
from beat2g1.robot import G1, fk, load_g1
from beat2g1.smplx import Y_UP_TO_Z_UP, BodyModel, joint_fk, rest_joints


@dataclass(frozen=True)
class RetargetResult:
    """A retargeted clip: canonical G1 motion (Z-up, soles grounded, initial heading removed), its report, and
    the subject's foot contacts (stored with the clip: ``contacts.to_arrays()``)."""

    motion: RobotMotion
    report: RetargetReport
    canonicalization: Canonicalization
    contacts: SubjectContacts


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
        self.segments = RobotSegments.of(self.robot)
        self.solver = IKSolver(ik_model(self.robot, self.config), self.config, self.robot.standing_qpos)

    def __call__(self, motion: Beat2Motion) -> RetargetResult:
        config, robot, fps = self.config, self.robot, float(motion.mocap_frame_rate)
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
        solution = self.solver.solve(targets)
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
                                             config.contacts))
        return RetargetResult(canonical, report, applied, contacts)
