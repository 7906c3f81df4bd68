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

from beat2g1.errors import ConfigurationError
from beat2g1.retarget.config import RetargetConfig
from beat2g1.retarget.contacts import SubjectContacts
from beat2g1.retarget.feet import pelvis_height
from beat2g1.retarget.hands import HandLegGeometry, abduct, softplus
from beat2g1.retarget.plan import FootTargets, foot_targets, plan_stances
from beat2g1.robot import G1, fk
from beat2g1.rotations import heading, quat_wxyz_to_matrix, rotation_z
from beat2g1.smplx import JOINT_NAMES, Y_UP_TO_Z_UP, JointPoses

C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
J = {name: k for k, name in enumerate(JOINT_NAMES)}
#: The robot links that mirror the subject's shoulder, elbow and wrist joints (upper arm, forearm, hand).
ARM_LINKS = ("shoulder_yaw_link", "elbow_link", "wrist_yaw_link")


@dataclass(frozen=True)
class Targets:
    """Per-task target poses: ``positions (T, K, 3)`` m and ``rotations (T, K, 3, 3)``, world frame.

    ``heading`` is the rotation that was applied to the subject's world to get here (identity if none).
    ``knees (T, 2)`` are knee angles (rad) for the posture task: the subject's floored flexion.  The default
    targets also carry the feet's plans (:mod:`beat2g1.retarget.plan`): ``held (T, K, 6)`` the task error rows
    held exactly and ``floor (T, 2)`` the lowest height each foot's sole points may reach (m).
    """

    positions: np.ndarray
    rotations: np.ndarray
    heading: np.ndarray = field(default_factory=lambda: np.eye(3))
    knees: np.ndarray | None = None
    held: np.ndarray | None = None
    floor: np.ndarray | None = None
    plans: tuple[FootTargets, ...] = ()


@dataclass(frozen=True)
class RobotSegments:
    """G1 offsets and segment lengths at q = 0, measured from the model (m)."""

    pelvis_height: float             # pelvis above the lowest sole point
    hip: np.ndarray                  # (2, 3) hip_roll_link origins in the pelvis frame, left/right (q = 0)
    hip_pitch: np.ndarray            # (2, 3) hip_pitch_link origins (on the hip pitch axis) in the pelvis frame
    torso: np.ndarray                # (3,) torso_link origin in the pelvis frame
    shoulder: np.ndarray             # (2, 3) shoulder pivots in the torso frame (_shoulders)
    thigh: float
    shin: float
    upper_arm: np.ndarray            # (2,) pivot -> elbow_link distance (m)
    forearm: float
    arm_offset: np.ndarray           # (2, 3, 3, 3) upper arm, forearm, hand orientation offsets (_arm_offsets)
    sole_points: np.ndarray          # (2, N, 3) sole points in the foot (ankle_roll_link) frame
    knee_angles: np.ndarray          # (A,) knee angle grid (rad) ...
    reach: np.ndarray                # (A,) ... and the hip_roll -> ankle_roll distance at each (m), other joints 0
    waist_range: np.ndarray          # (3, 2) waist yaw, roll, pitch ranges (rad), 0.02 rad inside the stops
    hand_legs: HandLegGeometry       # the legs' and hands' hulls the arm targets keep apart (beat2g1.retarget.hands)

    @property
    def ankle_height(self) -> float:
        """Height of the ankle_roll_link origin above the floor when the sole lies flat on it (m)."""
        return float(-self.sole_points[..., 2].min())

    @classmethod
    def of(cls, robot: G1) -> RobotSegments:
        poses = fk(np.zeros((1, 3)), [[1.0, 0.0, 0.0, 0.0]], np.zeros((1, 29)), robot)
        p = {name: poses.positions[0, k] for k, name in enumerate(robot.body_names)}

        def length(a: str, b: str) -> float:
            return float(np.mean([np.linalg.norm(p[f"{s}_{b}"] - p[f"{s}_{a}"]) for s in ("left", "right")]))

        return cls(
            arm_offset=np.stack([_arm_offsets(robot, side) for side in ("left", "right")]),
            pelvis_height=float(p["pelvis"][2] - poses.sole_points[0, ..., 2].min()),
            hip=np.stack([p[f"{s}_hip_roll_link"] - p["pelvis"] for s in ("left", "right")]),
            hip_pitch=np.stack([p[f"{s}_hip_pitch_link"] - p["pelvis"] for s in ("left", "right")]),
            torso=p["torso_link"] - p["pelvis"],
            thigh=length("hip_roll_link", "knee_link"), shin=length("knee_link", "ankle_roll_link"),
            forearm=length("elbow_link", "wrist_yaw_link"), **_shoulders(robot),
            sole_points=robot.sole_points.copy(), **_reach(robot),
            waist_range=np.array([[robot.joint_lower[j] + 0.02, robot.joint_upper[j] - 0.02] for j in robot.joint_index(
                ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"])]),
            hand_legs=HandLegGeometry.of(robot),
        )


def _shoulders(robot: G1) -> dict[str, np.ndarray]:
    """Each shoulder's pivot (torso frame) and the upper arm's length from it: the sphere that best fits the
    elbow_link origin over the shoulder's joint range (least squares, ``|e - S|^2 = R^2`` linear in ``S`` and
    ``R^2 - |S|^2``).  The G1's three shoulder axes do not meet, so no point is exact: measured, the elbow stays
    within 5.6 mm (std) of this sphere, against 10-14 mm of mean elbow error with the shoulder_roll_link origin as
    the pivot."""
    grid = np.stack(np.meshgrid(*(np.linspace(0.1, 0.9, 7),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pivots, lengths = [], []
    for side in ("left", "right"):
        joints = robot.joint_index([f"{side}_shoulder_{a}_joint" for a in ("pitch", "roll", "yaw")])
        q = np.zeros((len(grid), 29))
        q[:, joints] = robot.joint_lower[joints] + grid * (robot.joint_upper[joints] - robot.joint_lower[joints])
        poses = fk(np.zeros((len(grid), 3)), np.tile([1.0, 0.0, 0.0, 0.0], (len(grid), 1)), q, robot,
                   sole_points=False)
        torso = robot.body_index("torso_link")
        elbow = np.einsum("nji,nj->ni", poses.rotations[:, torso],
                          poses.position(f"{side}_elbow_link") - poses.positions[:, torso])
        solution = np.linalg.lstsq(np.column_stack([2.0 * elbow, np.ones(len(grid))]), (elbow**2).sum(axis=1),
                                   rcond=None)[0]
        pivots.append(solution[:3])
        lengths.append(float(np.sqrt(solution[3] + solution[:3] @ solution[:3])))
    return {"shoulder": np.array(pivots), "upper_arm": np.array(lengths)}


def _reach(robot: G1) -> dict[str, np.ndarray]:
    """The robot's hip_roll -> ankle_roll distance over its knee range (other joints 0), both legs averaged."""
    knee = np.linspace(max(robot.joint_lower[robot.joint_index("left_knee_joint")], -0.1), 2.5, 512)
    q = np.zeros((knee.size, 29))
    q[:, robot.joint_index(["left_knee_joint", "right_knee_joint"])] = knee[:, None]
    poses = fk(np.zeros((knee.size, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (knee.size, 1)), q, robot, sole_points=False)
    reach = np.mean([np.linalg.norm(poses.position(f"{s}_ankle_roll_link") - poses.position(f"{s}_hip_roll_link"),
                                    axis=1) for s in ("left", "right")], axis=0)
    return {"knee_angles": knee, "reach": reach}


def _arm_offsets(robot: G1, side: str) -> np.ndarray:
    """``C`` of the upper arm, forearm and hand (``shoulder_yaw_link``, ``elbow_link``, ``wrist_yaw_link``),
    ``(3, 3, 3)``: SMPL-X's rest pose is a T-pose (arms out sideways, palms down) with its joint frames aligned
    with the rest body.  The G1 matches it with a straight elbow (+pi/2) and the shoulder roll that makes its arm
    horizontal; with that pose's link orientations ``R_link``, ``C = R_yz^T Rz(-pi/2) R_link`` (the robot turned to
    face -y, the subject's rest heading), so that ``G_joint C`` is the robot link orientation for the subject's."""
    sign = 1.0 if side == "left" else -1.0
    rolls = np.linspace(1.0, 1.8, 801)
    q = np.zeros((rolls.size, 29))
    q[:, robot.joint_index(f"{side}_shoulder_roll_joint")] = sign * rolls
    q[:, robot.joint_index(f"{side}_elbow_joint")] = np.pi / 2
    poses = fk(np.zeros((rolls.size, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (rolls.size, 1)), q, robot, sole_points=False)
    rise = poses.position(f"{side}_wrist_yaw_link")[:, 2] - poses.position(f"{side}_shoulder_roll_link")[:, 2]
    best = int(np.argmin(np.abs(rise)))
    links = [poses.rotations[best, robot.body_index(f"{side}_{link}")] for link in ARM_LINKS]
    return np.stack([Y_UP_TO_Z_UP.T @ rotation_z(-np.pi / 2) @ link for link in links])


def waist_reachable(pelvis_rot: np.ndarray, torso_rot: np.ndarray, waist_range: np.ndarray) -> np.ndarray:
    """``(T, 3, 3)`` the torso orientation nearest ``torso_rot`` that the G1's waist can reach from ``pelvis_rot``.

    The waist turns the torso by ``Rz(yaw) Rx(roll) Ry(pitch)`` relative to the pelvis (``waist_yaw``, ``_roll``,
    ``_pitch``; both frames coincide at zero): the subject's relative rotation is split into those angles
    (``roll = asin R21``, ``pitch = atan2(-R20, R22)``, ``yaw = atan2(-R01, R11)``), each is clipped to its range
    ``waist_range (3, 2)`` (rad), and the result recomposed.  A speaker bending further than the waist can (its
    pitch stops at 30 degrees) would otherwise pull the pelvis, elbows and wrists off their targets; the arm targets
    then hang off the torso the robot can actually reach."""
    relative = np.swapaxes(pelvis_rot, -1, -2) @ torso_rot
    roll = np.arcsin(np.clip(relative[:, 2, 1], -1.0, 1.0))
    pitch = np.arctan2(-relative[:, 2, 0], relative[:, 2, 2])
    yaw = np.arctan2(-relative[:, 0, 1], relative[:, 1, 1])
    yaw, roll, pitch = (np.clip(angle, *limits) for angle, limits in zip((yaw, roll, pitch), waist_range, strict=True))
    return pelvis_rot @ rotation_z(yaw) @ _rotation_x(roll) @ _rotation_y(pitch)


def _rotation_x(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*np.shape(angle), 3, 3))
    out[..., 0, 0], out[..., 1, 1], out[..., 1, 2], out[..., 2, 1], out[..., 2, 2] = 1.0, c, -s, s, c
    return out


def _rotation_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*np.shape(angle), 3, 3))
    out[..., 1, 1], out[..., 0, 0], out[..., 0, 2], out[..., 2, 0], out[..., 2, 2] = 1.0, c, s, -s, c
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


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
        raise ConfigurationError("RetargetConfig.contacts: the 'segments' targets need a ContactSpec (only GMR's "
                         "targets run without one)")
    P, G = human.positions, human.rotations
    frames = P.shape[0]
    scale = robot.pelvis_height / (rest[J["pelvis"], 2] - floor)
    pelvis = np.empty((frames, 3))
    pelvis[:, :2] = (P[:, J["pelvis"], :2] - P[0, J["pelvis"], :2]) * scale
    pelvis[:, 2] = 0.0  # the height comes from the legs, below
    pelvis_rot = G[:, J["pelvis"]] @ C
    torso_rot = waist_reachable(pelvis_rot, G[:, J["spine3"]] @ C, robot.waist_range)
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
        floored = spec.knee_min_flexion_rad + softplus(theta - spec.knee_min_flexion_rad, spec.knee_softness_rad)
        # Along the subject's own hip -> ankle line, as far as the robot's leg reaches with the floored knee bend: a
        # straight leg bent to the floor shortens, its foot stays below the hip (turning the shin alone would put
        # it 4 cm behind, and pull the pelvis 3 cm forward off its target).
        direction = _unit(P[:, J[f"{side}_ankle"]] - P[:, J[f"{side}_hip"]])
        reach = np.interp(floored, robot.knee_angles, robot.reach) - spec.reach_margin_m
        legs.append((hip, direction, reach))
        knees.append(floored)
    # The feet's stances (anchors from the subject's planted runs), from the free foot targets' horizontal positions:
    # the robot's leg along the subject's, hanging off the pelvis path; then the pelvis height they allow; then
    # the feet's targets between stances (steps lifted clear of the contact band) from the free targets.
    lift = scale * contacts.clearance.reshape(frames, 2, 2).min(axis=2)        # the subject's foot lift, scaled
    free_rot = [G[:, J[f"{side}_ankle"]] @ C for side in ("left", "right")]
    free_xy = [pelvis[:, :2] + hip[:, :2] + reach[:, None] * direction[:, :2] for hip, direction, reach in legs]
    stances = [plan_stances(free_xy[k], heading(free_rot[k]), contacts.planted[:, k], lift[:, k], config.feet)
               for k in range(2)]
    anchors = np.stack([plan.anchors for plan in stances], axis=1)
    stance = np.stack([plan.mask for plan in stances], axis=1)
    subject_z = P[:, J["pelvis"], 2] - contacts.floor

    def feet_plans() -> list[FootTargets]:
        return [foot_targets(stances[k], pelvis + legs[k][0] + legs[k][2][:, None] * legs[k][1], free_rot[k],
                             robot.ankle_height, config.feet) for k in range(2)]

    pelvis[:, 2] = pelvis_height(legs, pelvis[:, :2], subject_z, stance, np.nan_to_num(anchors), scale,
                                 robot.ankle_height, spec)
    # The feet in the air cap the pelvis too (feet.py); their targets are then planned again from the lowered pelvis.
    swing = (np.stack([plan.position for plan in feet_plans()], axis=1), ~stance)
    pelvis[:, 2] = pelvis_height(legs, pelvis[:, :2], subject_z, stance, np.nan_to_num(anchors), scale,
                                 robot.ankle_height, spec, swing)
    plans = feet_plans()
    torso = pelvis + pelvis_rot @ robot.torso
    points, frames_rot = {"pelvis": pelvis}, {"pelvis": pelvis_rot, "spine3": torso_rot}
    for k, side in enumerate(("left", "right")):
        shoulder = torso + torso_rot @ robot.shoulder[k]
        elbow = shoulder + robot.upper_arm[k] * _unit(P[:, J[f"{side}_elbow"]] - P[:, J[f"{side}_shoulder"]])
        wrist = elbow + robot.forearm * _unit(P[:, J[f"{side}_wrist"]] - P[:, J[f"{side}_elbow"]])
        points |= {f"{side}_ankle": plans[k].position, f"{side}_shoulder": shoulder, f"{side}_elbow": elbow,
                   f"{side}_wrist": wrist}
        frames_rot[f"{side}_ankle"] = plans[k].rotation
        for link, joint in enumerate(("shoulder", "elbow", "wrist")):
            frames_rot[f"{side}_{joint}"] = G[:, J[f"{side}_{joint}"]] @ robot.arm_offset[k, link]
    if config.hand_legs is not None:
        abduct(points, frames_rot, pelvis_rot, robot.hand_legs, config.hand_legs)
    tasks = config.tasks
    held = np.zeros((frames, len(tasks), 6), dtype=bool)
    for k, side in enumerate(("left", "right")):
        held[:, [t.joint == f"{side}_ankle" for t in tasks]] = plans[k].held[:, None]
    positions = np.stack([points.get(t.joint, pelvis) for t in tasks], axis=1)
    rotations = np.stack([frames_rot.get(t.joint, G[:, J[t.joint]] @ C) for t in tasks], axis=1)
    targets = Targets(positions, rotations, knees=np.stack(knees, axis=1), held=held,
                      floor=np.stack([plan.floor for plan in plans], axis=1), plans=tuple(plans))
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
