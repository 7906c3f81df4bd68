"""SMPL-X -> Unitree G1 retargeting with mink IK on MuJoCo: the toolkit's default and a GMR reproduction."""

from beat2g1.retarget.clip import Retargeter, RetargetResult, subject_floor
from beat2g1.retarget.config import (
    PRESETS,
    RETARGET_CONFIG_VERSION,
    ClearanceSpec,
    RetargetConfig,
    TaskSpec,
    default_config,
    gmr_config,
    preset,
)
from beat2g1.retarget.report import RetargetReport

__all__ = [
    "PRESETS", "RETARGET_CONFIG_VERSION", "ClearanceSpec", "RetargetConfig", "RetargetReport",
    "RetargetResult", "Retargeter", "TaskSpec", "default_config", "gmr_config", "preset", "subject_floor",
]
