"""The G1's rigid-body dynamics model: pinocchio, built once per process from the toolkit's MJCF.

The model is parsed by ``pinocchio.buildModelFromMJCF`` from the same file as :func:`beat2g1.robot.load_g1`
(floating base, nq 36 with an (x, y, z, w) base quaternion, nv 35) and cached per robot asset.  Before it
is used it is checked against the asset: the file's sha256 must still be the one the robot was loaded
with, its 29 joints must be the robot's joints in the robot's order, and its total mass must equal
MuJoCo's (33.34 kg for the official G1).  Masses and inertias come from the MJCF's inertials.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from beat2g1.hashing import file_sha256
from beat2g1.robot import G1, RobotAsset, RobotAssetError

#: Relative tolerance of the mass check between pinocchio and MuJoCo.
MASS_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """A pinocchio model of one robot asset.

    Attributes:
        asset: the MJCF it was built from (path and sha256).
        model: the pinocchio model (joint 1 the free flyer, joints 2.. the 29 hinges in official order).
        foot_joints: pinocchio joint ids of the left and right foot bodies' joints (ankle roll).
        total_mass_kg: sum of the body masses.
    """

    asset: RobotAsset
    model: pin.Model
    foot_joints: tuple[int, int]
    total_mass_kg: float

    def data(self) -> pin.Data:
        """A fresh work buffer for the pinocchio algorithms."""
        return self.model.createData()

    def qpos(self, root_pos: np.ndarray, root_quat_wxyz: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``(T, 36)`` pinocchio configuration: xyz, quaternion (x, y, z, w), 29 joint angles."""
        return np.concatenate([root_pos, root_quat_wxyz[:, [1, 2, 3, 0]], q], axis=1)


@functools.cache
def _build(asset: RobotAsset, joint_names: tuple[str, ...], foot_body_names: tuple[str, str],
           mujoco_mass: float) -> DynamicsModel:
    path = asset.mjcf_path
    if not path.is_file() or file_sha256(path) != asset.sha256:
        raise RobotAssetError(
            f"{path}: the robot asset changed on disk since it was loaded (sha256 {asset.sha256[:12]} expected); "
            "reload the robot with beat2g1.robot.load_g1() so the dynamics model and kinematics use one file"
        )
    try:
        model = pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as error:
        raise RobotAssetError(f"{path}: pinocchio could not build the G1 dynamics model: {error}") from error
    names = tuple(model.names[j] for j in range(2, model.njoints))
    if model.nq != 7 + len(joint_names) or names != joint_names:
        raise RobotAssetError(
            f"{path}: pinocchio's joints {names[:3]}... (nq {model.nq}) are not the robot's joints "
            f"{joint_names[:3]}... (nq {7 + len(joint_names)}); the dynamics need the same G1 asset as the kinematics"
        )
    mass = float(sum(model.inertias[j].mass for j in range(model.njoints)))
    if abs(mass - mujoco_mass) > MASS_RTOL * mujoco_mass:
        raise RobotAssetError(f"{path}: pinocchio's total mass {mass:.6f} kg differs from MuJoCo's "
                              f"{mujoco_mass:.6f} kg; the MJCF's inertials were not read the same way")
    feet = []
    for body in foot_body_names:
        if not model.existFrame(body):
            raise RobotAssetError(f"{path}: no body {body!r} in the pinocchio model")
        feet.append(int(model.frames[model.getFrameId(body)].parentJoint))
    return DynamicsModel(asset=asset, model=model, foot_joints=(feet[0], feet[1]), total_mass_kg=mass)


def dynamics_model(robot: G1) -> DynamicsModel:
    """The pinocchio model of ``robot``'s asset (built on first use per process; module docstring).

    Raises:
        RobotAssetError: the MJCF changed since ``robot`` was loaded, or pinocchio reads other joints
            or another mass than MuJoCo (the message names the file).
    """
    feet = tuple(robot.body_names[b] for b in robot.foot_bodies)
    return _build(robot.asset, tuple(robot.joint_names), (feet[0], feet[1]), float(robot.model.body_mass.sum()))


def check_robot(model: DynamicsModel, robot: G1) -> None:
    """Refuse a robot whose asset is not the one ``model`` was built from (``RobotAssetError`` naming both)."""
    if robot.asset.sha256 != model.asset.sha256:
        raise RobotAssetError(
            f"robot asset {robot.asset.mjcf_path} (sha256 {robot.asset.sha256[:12]}) is not the asset of the "
            f"dynamics model {model.asset.mjcf_path} (sha256 {model.asset.sha256[:12]}); use one G1 asset for both"
        )
