"""The Unitree G1 29-DoF robot: asset resolution, embodiment and batched forward kinematics."""

from beat2g1.robot.asset import INSTALL_COMMAND, MJCF_ENV_VAR, RobotAsset, RobotAssetError, resolve_g1_asset
from beat2g1.robot.g1 import FEET, G1, JOINT_NAMES, NUM_JOINTS, ROBOT_NAME, StandingPose, load_g1
from beat2g1.robot.kinematics import BodyPoses, ForwardKinematics, fk

__all__ = [
    "FEET", "G1", "INSTALL_COMMAND", "JOINT_NAMES", "MJCF_ENV_VAR", "NUM_JOINTS", "ROBOT_NAME",
    "BodyPoses", "ForwardKinematics", "RobotAsset", "RobotAssetError", "StandingPose", "fk",
    "load_g1", "resolve_g1_asset",
]
