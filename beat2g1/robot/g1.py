"""The Unitree G1 29-DoF embodiment: joints, limits, body tree, standing pose and sole points.

Everything here is read from the MJCF (see :mod:`beat2g1.robot.asset`); the only literals are the
official joint order, which the file is checked against, and the standing pose's joint angles.

Sole points
-----------
Foot-ground error and contact sliding need a proxy for the sole surface.  The G1 MJCF models each
foot's sole with collision capsules lying flat in ``{left,right}_ankle_roll_link`` (mjlab: 7 capsules,
radius 0.01 m, centre line at z = -0.025 m, so the sole plane is z = -0.035 m).  For every collision
capsule of the foot body we take both end points of its centre segment and move them one radius
along the body's -z axis: these are the points of the capsule surface that touch a flat floor when
the foot is flat, and together they outline the sole (front and back edge of each capsule).
A collision sphere (Unitree's own XML uses four per foot) contributes its lowest point the same way.
"""

from __future__ import annotations

import difflib
import functools
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from beat2g1.robot.asset import RobotAsset, RobotAssetError, resolve_g1_asset
from beat2g1.rotations import quat_wxyz_to_matrix

ROBOT_NAME = "unitree_g1_29dof"

#: Official joint order (Unitree URDF/MJCF, qpos[7:]): left leg 6, right leg 6, waist 3, left arm 7,
#: right arm 7.  IsaacLab uses another order; every array of 29 angles in beat2g1 uses this one.
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{name}_joint"
    for name in (
        *(f"{side}_{j}" for side in ("left", "right")
          for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")),
        "waist_yaw", "waist_roll", "waist_pitch",
        *(f"{side}_{j}" for side in ("left", "right")
          for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                    "wrist_roll", "wrist_pitch", "wrist_yaw")),
    )
)
NUM_JOINTS = len(JOINT_NAMES)
FEET: tuple[str, str] = ("left", "right")
FOOT_BODIES: tuple[str, str] = ("left_ankle_roll_link", "right_ankle_roll_link")


@dataclass(frozen=True)
class StandingPose:
    """The default standing configuration (config version 1).

    Joint angles are mjlab's ``HOME_KEYFRAME`` for the G1 (knees slightly bent, arms relaxed);
    unlisted joints are 0.  The pelvis height is not stored: it is computed from the model so that
    the lowest sole point touches z = 0 with the base upright.
    """

    version: int = 1
    joint_positions: tuple[tuple[str, float], ...] = (
        ("left_hip_pitch_joint", -0.1), ("right_hip_pitch_joint", -0.1),
        ("left_knee_joint", 0.3), ("right_knee_joint", 0.3),
        ("left_ankle_pitch_joint", -0.2), ("right_ankle_pitch_joint", -0.2),
        ("left_shoulder_pitch_joint", 0.2), ("right_shoulder_pitch_joint", 0.2),
        ("left_shoulder_roll_joint", 0.2), ("right_shoulder_roll_joint", -0.2),
        ("left_elbow_joint", 1.28), ("right_elbow_joint", 1.28),
    )


@dataclass(frozen=True, eq=False)
class G1:
    """The G1 model as loaded from one MJCF file.

    Attributes:
        asset: where the MJCF came from and its sha256.
        model: the compiled MuJoCo model (nq 36: free base xyz + wxyz quaternion, then 29 hinges).
        joint_names: the 29 hinge names in :data:`JOINT_NAMES` order.
        joint_lower, joint_upper: ``(29,)`` position limits in rad.
        body_names: the 30 bodies (MuJoCo body ``i + 1`` is ``body_names[i]``; world excluded),
            parents before children, ``body_names[0] == "pelvis"``.
        body_parents: ``(30,)`` index of each body's parent in ``body_names``; -1 for the pelvis.
        body_joints: ``(30,)`` index in ``q`` of the hinge moving each body; -1 for the pelvis.
        standing_qpos: ``(36,)`` default standing configuration, soles on z = 0.
        sole_points: ``(2, N, 3)`` sole points of the left and right foot in their foot body frame (m).
        foot_bodies: ``(2,)`` indices in ``body_names`` of the left and right foot bodies.
    """

    asset: RobotAsset
    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    body_names: tuple[str, ...]
    body_parents: np.ndarray
    body_joints: np.ndarray
    standing_qpos: np.ndarray
    sole_points: np.ndarray
    foot_bodies: np.ndarray

    @property
    def num_bodies(self) -> int:
        return len(self.body_names)

    @property
    def standing_root_position(self) -> np.ndarray:
        """``(3,)`` pelvis position of the standing pose: ``(0, 0, h)`` with soles on the ground."""
        return self.standing_qpos[:3].copy()

    @property
    def standing_joint_positions(self) -> np.ndarray:
        return self.standing_qpos[7:].copy()

    def joint_index(self, names: str | Iterable[str]) -> int | np.ndarray:
        """Index (or indices) in ``q`` of joint names; ``ValueError`` names an unknown one."""
        if isinstance(names, str):
            return self._index(names, self.joint_names, "joint")
        return np.array([self._index(n, self.joint_names, "joint") for n in names], dtype=int)

    def body_index(self, name: str) -> int:
        """Index in :attr:`body_names` of a body; ``ValueError`` names an unknown one."""
        return self._index(name, self.body_names, "body")

    def joint_vector(self, values: Mapping[str, float], base: np.ndarray | None = None) -> np.ndarray:
        """``(29,)`` joint angles from ``{joint name: rad}``, other joints from ``base`` (default 0)."""
        q = np.zeros(NUM_JOINTS) if base is None else np.array(base, dtype=np.float64, copy=True)
        for name, value in values.items():
            q[self.joint_index(name)] = float(value)
        return q

    @staticmethod
    def _index(name: str, names: tuple[str, ...], kind: str) -> int:
        try:
            return names.index(name)
        except ValueError:
            close = difflib.get_close_matches(name, names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else f"; known: {', '.join(names)}"
            raise ValueError(f"unknown G1 {kind} name {name!r}{hint}") from None


def _check_structure(model: mujoco.MjModel, path: os.PathLike[str]) -> None:
    if model.nq != 7 + NUM_JOINTS or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise RobotAssetError(
            f"{path}: expected a floating-base G1 with nq = 36 (free joint + 29 hinges), got nq = {model.nq}"
        )
    names = tuple(model.joint(j).name for j in range(1, model.njnt))
    if names != JOINT_NAMES:
        pairs = enumerate(zip(names, JOINT_NAMES, strict=False))
        diff = [f"  #{i}: {a!r} vs official {b!r}" for i, (a, b) in pairs if a != b]
        raise RobotAssetError(
            f"{path}: joints are not the official G1 29-DoF set in the official order "
            f"({len(names)} hinges found):\n" + "\n".join(diff[:10] or [f"  {names}"])
        )
    if not np.all(model.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE):
        raise RobotAssetError(f"{path}: every non-root joint must be a hinge")


def _sole_points(model: mujoco.MjModel, body_id: int) -> np.ndarray:
    """Lowest points of the foot body's collision capsules (both ends) and spheres, body frame."""
    down = np.array([0.0, 0.0, -1.0])
    points = []
    for g in np.flatnonzero(model.geom_bodyid == body_id):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual geometry
        centre, radius = model.geom_pos[g], model.geom_size[g, 0]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            points.append(centre + radius * down)
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = quat_wxyz_to_matrix(model.geom_quat[g])[:, 2]
            if abs(axis[2]) > 1e-6:
                raise RobotAssetError(f"foot capsule {model.geom(g).name!r} is not parallel to the sole plane")
            half = model.geom_size[g, 1]
            points += [centre + half * axis + radius * down, centre - half * axis + radius * down]
    if not points:
        raise RobotAssetError(f"no collision capsule or sphere on foot body {model.body(body_id).name!r}")
    return np.array(points)


def _standing_qpos(model: mujoco.MjModel, q: np.ndarray, sole_points: np.ndarray, feet: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = np.concatenate([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], q])
    mujoco.mj_kinematics(model, data)
    lowest = min(
        (data.xpos[b] + sole_points[k] @ data.xmat[b].reshape(3, 3).T)[:, 2].min()
        for k, b in enumerate(feet)
    )
    qpos = data.qpos.copy()
    qpos[2] = -lowest
    return qpos


@functools.cache
def _load(asset: RobotAsset, standing: StandingPose) -> G1:
    path = asset.mjcf_path
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise RobotAssetError(f"MuJoCo could not load {path}: {error}") from error
    _check_structure(model, path)
    body_names = tuple(model.body(b).name for b in range(1, model.nbody))
    parents = model.body_parentid[1:] - 1
    joints = np.full(len(body_names), -1)
    for j in range(1, model.njnt):
        joints[model.jnt_bodyid[j] - 1] = j - 1
    feet = np.array([body_names.index(name) for name in FOOT_BODIES])
    soles = [_sole_points(model, b + 1) for b in feet]
    if soles[0].shape != soles[1].shape:
        raise RobotAssetError(f"{path}: left and right feet have different sole geometry")
    sole_points = np.stack(soles)
    lower, upper = model.jnt_range[1:, 0].copy(), model.jnt_range[1:, 1].copy()
    q_stand = np.zeros(NUM_JOINTS)
    for name, value in standing.joint_positions:
        q_stand[G1._index(name, JOINT_NAMES, "joint")] = value
    robot = G1(
        asset=asset, model=model, joint_names=JOINT_NAMES, joint_lower=lower, joint_upper=upper,
        body_names=body_names, body_parents=parents, body_joints=joints,
        standing_qpos=_standing_qpos(model, q_stand, sole_points, feet + 1),
        sole_points=sole_points, foot_bodies=feet,
    )
    for array in (lower, upper, parents, joints, sole_points, feet, robot.standing_qpos):
        array.setflags(write=False)
    return robot


def load_g1(mjcf: str | os.PathLike[str] | None = None, standing: StandingPose | None = None) -> G1:
    """Load (once per file content) the G1 embodiment; see :func:`resolve_g1_asset` for ``mjcf``."""
    asset = resolve_g1_asset(mjcf)
    return _load(asset, standing or StandingPose())
