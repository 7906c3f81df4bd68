"""IK targets: SMPL-X joint poses (Z-up world) -> robot body poses, vectorised over frames.

Frames.  After the Y-up -> Z-up conversion the canonical SMPL-X axes x = subject's left, y = up, z = forward
become world (x, z, -y), so a joint frame at rest has those axes.  A G1 body at rest has
x = forward, y = left, z = up.  So a robot body mirrors the subject's joint ``i`` with
``R_robot = G_i C`` where ``C = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]`` maps robot axes to SMPL-X joint axes
(GMR's pelvis offset quaternion (0.5, -0.5, -0.5, -0.5) is the same matrix).

Default ("segments") targets keep the subject's limb *directions* and the robot's own *lengths*:

* pelvis: horizontal path scaled by ``s = h_robot / h_subject``, the pelvis heights of robot (q = 0,
  soles on the ground) and subject (rest pose, above its lowest vertex); orientation ``G_pelvis C``;
  height from the robot's own legs (:mod:`beat2g1.retarget.feet`);
* hips and torso origin: the robot's own offsets from its pelvis, carried by the target pelvis pose;
  shoulders: the robot's offsets from its torso, carried by the target torso orientation
  ``G_spine3 C``;
* ankle = hip + d(theta') u, where ``u`` is the direction of ``L_thigh u1 + L_shin u2'`` (the subject's
  thigh direction ``u1`` and shin direction ``u2'``), ``theta'`` the subject's knee flexion about its
  knee axis with a smooth floor (``u2'`` is ``u2`` turned about that axis to match), and ``d(theta)`` the
  robot's own hip-to-ankle distance at knee angle ``theta``; elbow = shoulder + L_upper u(shoulder ->
  elbow), wrist = elbow + L_fore u(elbow -> wrist); feet keep the subject's ankle orientation
  ``G_ankle C`` and hands its wrist orientation ``G_wrist C_hand`` (see :func:`_wrist_offset`);
* planted feet are held where they landed, flat on the floor (:mod:`beat2g1.retarget.feet`).

The result is rotated about the vertical through the frame-0 pelvis so that the robot starts facing +x
at the origin (a large initial heading difference breaks warm-started IK, GMR #24).
GMR targets follow GMR exactly (see :func:`gmr_targets`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from beat2g1.retarget.config import RetargetConfig
from beat2g1.retarget.contacts import SubjectContacts
from beat2g1.retarget.feet import hold_planted_feet, pelvis_height
from beat2g1.robot import G1, fk
from beat2g1.rotations import heading, quat_wxyz_to_matrix, rotation_z
from beat2g1.smplx import JOINT_NAMES, Y_UP_TO_Z_UP, JointPoses

C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
J = {name: k for k, name in enumerate(JOINT_NAMES)}


@dataclass(frozen=True)
class Targets:
    """Per-task target poses: ``positions (T, K, 3)`` m and ``rotations (T, K, 3, 3)``, world frame.

    ``heading`` is the rotation that was applied to the subject's world to get here (identity if none).
    ``locked (T, K)`` marks the frames on which a task is held exactly (an IK equality constraint: a
    planted foot); ``knees (T, 2)`` are knee angles (rad) for the posture task: the subject's floored flexion.
    """

    positions: np.ndarray
    rotations: np.ndarray
    heading: np.ndarray = field(default_factory=lambda: np.eye(3))
    locked: np.ndarray | None = None
    knees: np.ndarray | None = None


@dataclass(frozen=True)
class RobotSegments:
    """G1 offsets and segment lengths at q = 0, measured from the model (m)."""

    pelvis_height: float             # pelvis above the lowest sole point
    hip: np.ndarray                  # (2, 3) hip_roll_link origins in the pelvis frame, left/right (q = 0)
    hip_pitch: np.ndarray            # (2, 3) hip_pitch_link origins (on the hip pitch axis) in the pelvis frame
    torso: np.ndarray                # (3,) torso_link origin in the pelvis frame
    shoulder: np.ndarray             # (2, 3) shoulder_roll_link origins in the torso frame
    thigh: float
    shin: float
    upper_arm: float
    forearm: float
    wrist_offset: np.ndarray         # (2, 3, 3) hand orientation offsets, left/right (see ``of``)
    sole_points: np.ndarray          # (2, N, 3) sole points in the foot (ankle_roll_link) frame
    knee_angles: np.ndarray          # (A,) knee angle grid (rad) ...
    reach: np.ndarray                # (A,) ... and the hip_roll -> ankle_roll distance at each (m), other joints 0

    @property
    def ankle_height(self) -> float:
        """Height of the ankle_roll_link origin above the floor when the sole lies flat on it (m)."""
        return float(-self.sole_points[..., 2].min())

    @classmethod
    def of(cls, robot: G1) -> RobotSegments:
        poses = fk(np.zeros((1, 3)), [[1.0, 0.0, 0.0, 0.0]], np.zeros((1, 29)), robot)
        p = {name: poses.positions[0, k] for k, name in enumerate(robot.body_names)}
        torso_rotation = poses.rotations[0, robot.body_index("torso_link")]

        def length(a: str, b: str) -> float:
            return float(np.mean([np.linalg.norm(p[f"{s}_{b}"] - p[f"{s}_{a}"]) for s in ("left", "right")]))

        return cls(
            wrist_offset=np.stack([_wrist_offset(robot, side) for side in ("left", "right")]),
            pelvis_height=float(p["pelvis"][2] - poses.sole_points[0, ..., 2].min()),
            hip=np.stack([p[f"{s}_hip_roll_link"] - p["pelvis"] for s in ("left", "right")]),
            hip_pitch=np.stack([p[f"{s}_hip_pitch_link"] - p["pelvis"] for s in ("left", "right")]),
            torso=p["torso_link"] - p["pelvis"],
            shoulder=np.stack([torso_rotation.T @ (p[f"{s}_shoulder_roll_link"] - p["torso_link"])
                               for s in ("left", "right")]),
            thigh=length("hip_roll_link", "knee_link"), shin=length("knee_link", "ankle_roll_link"),
            upper_arm=length("shoulder_roll_link", "elbow_link"), forearm=length("elbow_link", "wrist_yaw_link"),
            sole_points=robot.sole_points.copy(), **_reach(robot),
        )


def _reach(robot: G1) -> dict[str, np.ndarray]:
    """The robot's hip_roll -> ankle_roll distance over its knee range (other joints 0), both legs averaged."""
    knee = np.linspace(max(robot.joint_lower[robot.joint_index("left_knee_joint")], -0.1), 2.5, 512)
    q = np.zeros((knee.size, 29))
    q[:, robot.joint_index(["left_knee_joint", "right_knee_joint"])] = knee[:, None]
    poses = fk(np.zeros((knee.size, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (knee.size, 1)), q, robot, sole_points=False)
    reach = np.mean([np.linalg.norm(poses.position(f"{s}_ankle_roll_link") - poses.position(f"{s}_hip_roll_link"),
                                    axis=1) for s in ("left", "right")], axis=0)
    return {"knee_angles": knee, "reach": reach}


def _wrist_offset(robot: G1, side: str) -> np.ndarray:
    """``C`` for a hand: SMPL-X's rest wrist frame is a T-pose hand (arm out sideways, palm down).  The G1
    matches it with a straight elbow (+pi/2) and the shoulder roll that makes its arm horizontal, with hand
    orientation ``R_wrist``; so ``C = R_yz^T Rz(-pi/2) R_wrist`` (the robot turned to face -y,
    the subject's rest heading), so that ``G_wrist C`` is the robot hand orientation for the subject's."""
    sign = 1.0 if side == "left" else -1.0
    rolls = np.linspace(1.0, 1.8, 801)
    q = np.zeros((rolls.size, 29))
    q[:, robot.joint_index(f"{side}_shoulder_roll_joint")] = sign * rolls
    q[:, robot.joint_index(f"{side}_elbow_joint")] = np.pi / 2
    poses = fk(np.zeros((rolls.size, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (rolls.size, 1)), q, robot, sole_points=False)
    rise = poses.position(f"{side}_wrist_yaw_link")[:, 2] - poses.position(f"{side}_shoulder_roll_link")[:, 2]
    wrist = poses.rotations[int(np.argmin(np.abs(rise))), robot.body_index(f"{side}_wrist_yaw_link")]
    return Y_UP_TO_Z_UP.T @ rotation_z(-np.pi / 2) @ wrist


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _softplus(x: np.ndarray, softness: float) -> np.ndarray:
    """Smooth ``max(x, 0)``: ``softness * log(1 + exp(x / softness))``."""
    return softness * np.logaddexp(0.0, np.asarray(x) / softness)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotation of vectors ``v (T, 3)`` about unit ``axis (T, 3)`` by ``angle (T,)`` rad."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.einsum("ti,ti->t", axis, v)[:, None] * (1.0 - c)


def knee_flexion(thigh: np.ndarray, shin: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed flexion (rad) of unit ``shin`` from unit ``thigh`` about the knee's unit ``axis`` (all ``(T, 3)``):
    ``atan2(axis . (thigh x shin), thigh . shin)``; positive bends the shin backwards (a real knee bend)."""
    return np.arctan2(np.einsum("ti,ti->t", axis, np.cross(thigh, shin)), np.einsum("ti,ti->t", thigh, shin))


def _leg(P: np.ndarray, G: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unit thigh and shin directions, knee axis (the knee joint frame's x: the subject's left) and flexion."""
    thigh = _unit(P[:, J[f"{side}_knee"]] - P[:, J[f"{side}_hip"]])
    shin = _unit(P[:, J[f"{side}_ankle"]] - P[:, J[f"{side}_knee"]])
    axis = _unit(G[:, J[f"{side}_knee"], :, 0])
    return thigh, shin, axis, knee_flexion(thigh, shin, axis)


def subject_knee_flexion(human: JointPoses) -> np.ndarray:
    """``(T, 2)`` the subject's signed left/right knee flexion (rad, :func:`knee_flexion`)."""
    return np.stack([_leg(human.positions, human.rotations, side)[3] for side in ("left", "right")], axis=1)


def segment_targets(
    human: JointPoses, rest: np.ndarray, floor: float, robot: RobotSegments, config: RetargetConfig,
    contacts: SubjectContacts,
) -> Targets:
    """Default targets (module docstring).

    Args:
        human: SMPL-X joint poses in the Z-up world.
        rest: ``(55, 3)`` the subject's rest joints in the Z-up model frame.
        floor: the subject's rest-pose lowest vertex height in the same frame as ``rest`` (m).
        robot: G1 offsets and lengths.
        contacts: the subject's floor and foot contacts (:func:`beat2g1.retarget.contacts.detect_contacts`).
    """
    spec = config.contacts
    if spec is None:
        raise ValueError("RetargetConfig.contacts: the 'segments' targets need a ContactSpec (only GMR's "
                         "targets run without one)")
    P, G = human.positions, human.rotations
    frames = P.shape[0]
    scale = robot.pelvis_height / (rest[J["pelvis"], 2] - floor)
    pelvis = np.empty((frames, 3))
    pelvis[:, :2] = (P[:, J["pelvis"], :2] - P[0, J["pelvis"], :2]) * scale
    pelvis[:, 2] = 0.0  # the height comes from the legs, below
    pelvis_rot, torso_rot = G[:, J["pelvis"]] @ C, G[:, J["spine3"]] @ C
    legs, knees = [], []
    for k, side in enumerate(("left", "right")):
        thigh, shin, axis, theta = _leg(P, G, side)
        # The hip_roll origin (the leg's reach is measured from it) swings with the hip pitch, about the pitch
        # axis through hip_pitch_link: 5 mm of height at 0.6 rad, more than a near-straight knee's slack.
        local = np.einsum("tji,tj->ti", pelvis_rot, thigh)
        pitch = np.arctan2(-local[:, 0], -local[:, 2])
        c, s_ = np.cos(pitch), np.sin(pitch)
        arm = robot.hip[k] - robot.hip_pitch[k]
        swung = np.column_stack([arm[0] * c + arm[2] * s_, np.full(frames, arm[1]), -arm[0] * s_ + arm[2] * c])
        hip = pelvis_rot @ robot.hip_pitch[k] + np.einsum("tij,tj->ti", pelvis_rot, swung)  # relative to the pelvis
        floored = spec.knee_min_flexion_rad + _softplus(theta - spec.knee_min_flexion_rad, spec.knee_softness_rad)
        shin = _rotate(shin, axis, floored - theta)
        direction = _unit(robot.thigh * thigh + robot.shin * shin)
        reach = np.interp(floored, robot.knee_angles, robot.reach) - spec.reach_margin_m
        legs.append((hip, direction, reach))
        knees.append(floored)
    pelvis[:, 2] = pelvis_height(legs, pelvis[:, :2], P[:, J["pelvis"], 2], contacts, scale, robot.ankle_height, spec)
    torso = pelvis + pelvis_rot @ robot.torso
    points, frames_rot = {"pelvis": pelvis}, {"pelvis": pelvis_rot, "spine3": torso_rot}
    for k, side in enumerate(("left", "right")):
        hip, direction, reach = legs[k]
        shoulder = torso + torso_rot @ robot.shoulder[k]
        elbow = shoulder + robot.upper_arm * _unit(P[:, J[f"{side}_elbow"]] - P[:, J[f"{side}_shoulder"]])
        wrist = elbow + robot.forearm * _unit(P[:, J[f"{side}_wrist"]] - P[:, J[f"{side}_elbow"]])
        points |= {f"{side}_hip": pelvis + hip, f"{side}_ankle": pelvis + hip + reach[:, None] * direction,
                   f"{side}_shoulder": shoulder, f"{side}_elbow": elbow, f"{side}_wrist": wrist}
        frames_rot[f"{side}_ankle"] = G[:, J[f"{side}_ankle"]] @ C
        frames_rot[f"{side}_wrist"] = G[:, J[f"{side}_wrist"]] @ robot.wrist_offset[k]
    locked = np.zeros((frames, len(config.tasks)), dtype=bool)
    for k, side in enumerate(("left", "right")):
        name = f"{side}_ankle"
        points[name], frames_rot[name] = hold_planted_feet(
            points[name], frames_rot[name], contacts.planted[:, k], contacts.clearance[:, 2 * k:2 * k + 2].min(axis=1),
            contacts.planted[:, 1 - k], robot.sole_points[k], robot.ankle_height, spec)
        locked[:, [t.joint == name for t in config.tasks]] = contacts.planted[:, [k]]
    positions = np.stack([points.get(t.joint, pelvis) for t in config.tasks], axis=1)
    rotations = np.stack([frames_rot.get(t.joint, G[:, J[t.joint]] @ C) for t in config.tasks], axis=1)
    targets = Targets(positions, rotations, locked=locked, knees=np.stack(knees, axis=1))
    return _start_facing_x(targets, pelvis_rot[0], pelvis[0])


def gmr_targets(human: JointPoses, betas: np.ndarray, config: RetargetConfig) -> Targets:
    """GMR's rule (retargeting.md §1): human height ``h = 1.66 + 0.1 beta_0``; each body's scale
    ``s_b h / 1.8``; ``p' = (p - root) s_b + root s_root``; ``R' = G R_offset``; ``p'' = p' + R' t_offset``.
    Followed by GMR's ``ROOT_ORIGIN_OFFSET`` (frame-0 root xy to the origin); GMR does not re-orient."""
    P, G = human.positions, human.rotations
    ratio = (1.66 + 0.1 * float(betas[0])) / 1.8
    root = P[:, J["pelvis"]]
    root_scale = ratio * next(t.scale for t in config.tasks if t.body == "pelvis")
    positions, rotations = [], []
    for task in config.tasks:
        p = (P[:, J[task.joint]] - root) * (task.scale * ratio) + root * root_scale
        R = G[:, J[task.joint]] @ quat_wxyz_to_matrix(np.asarray(task.rotation_offset))
        positions.append(p + R @ np.asarray(task.position_offset))
        rotations.append(R)
    positions = np.stack(positions, axis=1)
    positions[..., :2] -= root[0, :2] * root_scale
    return Targets(positions, np.stack(rotations, axis=1))


def _start_facing_x(targets: Targets, pelvis_rotation: np.ndarray, pelvis_position: np.ndarray) -> Targets:
    undo = rotation_z(-heading(pelvis_rotation))
    origin = np.array([pelvis_position[0], pelvis_position[1], 0.0])
    return replace(targets, positions=(targets.positions - origin) @ undo.T, rotations=undo @ targets.rotations,
                   heading=undo)
