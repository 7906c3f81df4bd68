"""IK targets: SMPL-X joint poses (Z-up world) -> robot body poses, vectorised over frames.

Frames.  After the Y-up -> Z-up conversion the canonical SMPL-X axes x = subject's left, y = up, z = forward
become world (x, z, -y), so a joint frame at rest has those axes.  A G1 body at rest has
x = forward, y = left, z = up.  So a robot body mirrors the subject's joint ``i`` with
``R_robot = G_i C`` where ``C = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]`` maps robot axes to SMPL-X joint axes
(GMR's pelvis offset quaternion (0.5, -0.5, -0.5, -0.5) is the same matrix).

Default ("segments") targets keep the subject's limb *directions* and the robot's own *lengths*:

* pelvis: horizontal path and height above the subject's floor scaled by ``s = h_robot / h_subject``,
  the pelvis heights of robot (q = 0, soles on the ground) and subject (rest pose, above its lowest
  vertex); orientation ``G_pelvis C``;
* hips and torso origin: the robot's own offsets from its pelvis, carried by the target pelvis pose;
  shoulders: the robot's offsets from its torso, carried by the target torso orientation
  ``G_spine3 C``;
* knee = hip + L_thigh u(hip -> knee), ankle = knee + L_shin u(knee -> ankle), and likewise
  elbow/wrist from the shoulder, with ``L`` the robot's segment lengths and ``u`` the subject's unit
  bone directions; feet keep the subject's ankle orientation ``G_ankle C`` and hands its wrist
  orientation ``G_wrist C_hand`` (see :func:`_wrist_offset`).

The result is rotated about the vertical through the frame-0 pelvis so that the robot starts facing +x
at the origin (a large initial heading difference breaks warm-started IK, GMR #24).
GMR targets follow GMR exactly (see :func:`gmr_targets`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from beat2g1.retarget.config import RetargetConfig
from beat2g1.robot import G1, fk
from beat2g1.rotations import heading, quat_wxyz_to_matrix, rotation_z
from beat2g1.smplx import JOINT_NAMES, Y_UP_TO_Z_UP, JointPoses

C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
J = {name: k for k, name in enumerate(JOINT_NAMES)}


@dataclass(frozen=True)
class Targets:
    """Per-task target poses: ``positions (T, K, 3)`` m and ``rotations (T, K, 3, 3)``, world frame.

    ``heading`` is the rotation that was applied to the subject's world to get here (identity if none).
    """

    positions: np.ndarray
    rotations: np.ndarray
    heading: np.ndarray = field(default_factory=lambda: np.eye(3))


@dataclass(frozen=True)
class RobotSegments:
    """G1 offsets and segment lengths at q = 0, measured from the model (m)."""

    pelvis_height: float             # pelvis above the lowest sole point
    hip: np.ndarray                  # (2, 3) hip_roll_link origins in the pelvis frame, left/right
    torso: np.ndarray                # (3,) torso_link origin in the pelvis frame
    shoulder: np.ndarray             # (2, 3) shoulder_roll_link origins in the torso frame
    thigh: float
    shin: float
    upper_arm: float
    forearm: float
    wrist_offset: np.ndarray         # (2, 3, 3) hand orientation offsets, left/right (see ``of``)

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
            torso=p["torso_link"] - p["pelvis"],
            shoulder=np.stack([torso_rotation.T @ (p[f"{s}_shoulder_roll_link"] - p["torso_link"])
                               for s in ("left", "right")]),
            thigh=length("hip_roll_link", "knee_link"), shin=length("knee_link", "ankle_roll_link"),
            upper_arm=length("shoulder_roll_link", "elbow_link"), forearm=length("elbow_link", "wrist_yaw_link"),
        )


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


def segment_targets(
    human: JointPoses, rest: np.ndarray, floor: float, robot: RobotSegments, config: RetargetConfig
) -> Targets:
    """Default targets (module docstring).

    Args:
        human: SMPL-X joint poses in the Z-up world.
        rest: ``(55, 3)`` the subject's rest joints in the Z-up model frame.
        floor: the subject's rest-pose lowest vertex height in the same frame as ``rest`` (m).
        robot: G1 offsets and lengths.
    """
    P, G = human.positions, human.rotations
    frames = P.shape[0]
    scale = robot.pelvis_height / (rest[J["pelvis"], 2] - floor)
    ankle_rest = rest[[J["left_ankle"], J["right_ankle"]], 2] - floor
    # The subject's floor in the world: where its ankles sit at their rest height when lowest.
    world_floor = float(np.min(P[:, [J["left_ankle"], J["right_ankle"]], 2] - ankle_rest))
    pelvis = np.empty((frames, 3))
    pelvis[:, :2] = (P[:, J["pelvis"], :2] - P[0, J["pelvis"], :2]) * scale
    pelvis[:, 2] = (P[:, J["pelvis"], 2] - world_floor) * scale
    pelvis_rot, torso_rot = G[:, J["pelvis"]] @ C, G[:, J["spine3"]] @ C
    torso = pelvis + pelvis_rot @ robot.torso
    points, frames_rot = {"pelvis": pelvis}, {"pelvis": pelvis_rot, "spine3": torso_rot}
    for k, side in enumerate(("left", "right")):
        hip = pelvis + pelvis_rot @ robot.hip[k]
        knee = hip + robot.thigh * _unit(P[:, J[f"{side}_knee"]] - P[:, J[f"{side}_hip"]])
        ankle = knee + robot.shin * _unit(P[:, J[f"{side}_ankle"]] - P[:, J[f"{side}_knee"]])
        shoulder = torso + torso_rot @ robot.shoulder[k]
        elbow = shoulder + robot.upper_arm * _unit(P[:, J[f"{side}_elbow"]] - P[:, J[f"{side}_shoulder"]])
        wrist = elbow + robot.forearm * _unit(P[:, J[f"{side}_wrist"]] - P[:, J[f"{side}_elbow"]])
        points |= {f"{side}_hip": hip, f"{side}_knee": knee, f"{side}_ankle": ankle, f"{side}_shoulder": shoulder,
                   f"{side}_elbow": elbow, f"{side}_wrist": wrist}
        frames_rot[f"{side}_ankle"] = G[:, J[f"{side}_ankle"]] @ C
        frames_rot[f"{side}_wrist"] = G[:, J[f"{side}_wrist"]] @ robot.wrist_offset[k]
    positions = np.stack([points.get(t.joint, pelvis) for t in config.tasks], axis=1)
    rotations = np.stack([frames_rot.get(t.joint, G[:, J[t.joint]] @ C) for t in config.tasks], axis=1)
    return _start_facing_x(Targets(positions, rotations), pelvis_rot[0], pelvis[0])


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
    return Targets((targets.positions - origin) @ undo.T, undo @ targets.rotations, undo)
