"""The G1's motor table: effort and velocity limit of every joint (the one table in the project).

Source: mjlab 1.6.0, ``asset_zoo/robots/unitree_g1/g1_constants.py`` (``ACTUATOR_5020``,
``ACTUATOR_7520_14``, ``ACTUATOR_7520_22``, ``ACTUATOR_4010`` and the actuator groups built from them;
Unitree's motor specifications).  The MJCF has no actuators, so these limits are not in the robot
asset.  Ankle pitch/roll and waist pitch/roll are four-bar linkages driven by two 5020 motors: mjlab
doubles the effort limit (50 N·m) and keeps the velocity limit (37 rad/s).

==================  =====================================================  ======  =======
motor               joints                                                 N·m     rad/s
==================  =====================================================  ======  =======
7520-22             hip roll, knee                                         139     20
7520-14             hip pitch, hip yaw, waist yaw                          88      32
2 x 5020 (linkage)  ankle pitch, ankle roll, waist pitch, waist roll       50      37
5020                shoulder pitch/roll/yaw, elbow, wrist roll             25      37
4010                wrist pitch, wrist yaw                                 5       22
==================  =====================================================  ======  =======
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MOTOR_SOURCE = "mjlab 1.6.0 asset_zoo/robots/unitree_g1/g1_constants.py"


@dataclass(frozen=True)
class Motor:
    """One motor type: ``effort_n_m`` peak joint torque (N·m), ``velocity_rad_s`` joint speed limit (rad/s)."""

    name: str
    effort_n_m: float
    velocity_rad_s: float


M7520_22 = Motor("7520-22", 139.0, 20.0)
M7520_14 = Motor("7520-14", 88.0, 32.0)
M5020_LINKAGE = Motor("2x5020 linkage", 50.0, 37.0)
M5020 = Motor("5020", 25.0, 37.0)
M4010 = Motor("4010", 5.0, 22.0)

#: Joint-name suffix (after ``left_``/``right_``) -> motor, as mjlab's actuator groups assign them.
_BY_JOINT: dict[str, Motor] = {
    "hip_roll": M7520_22, "knee": M7520_22,
    "hip_pitch": M7520_14, "hip_yaw": M7520_14, "waist_yaw": M7520_14,
    "ankle_pitch": M5020_LINKAGE, "ankle_roll": M5020_LINKAGE, "waist_pitch": M5020_LINKAGE,
    "waist_roll": M5020_LINKAGE,
    "shoulder_pitch": M5020, "shoulder_roll": M5020, "shoulder_yaw": M5020, "elbow": M5020, "wrist_roll": M5020,
    "wrist_pitch": M4010, "wrist_yaw": M4010,
}


def motor_of(joint_name: str) -> Motor | None:
    """The motor driving joint ``joint_name`` (e.g. ``"left_knee_joint"``), or ``None`` if it is not in the table."""
    key = joint_name.removesuffix("_joint").removeprefix("left_").removeprefix("right_")
    return _BY_JOINT.get(key)


@dataclass(frozen=True)
class MotorLimits:
    """Per-joint limits in a joint order; NaN for a joint missing from the table (its ratios are NaN).

    Attributes:
        joint_names: the joints, in order.
        effort_n_m: ``(J,)`` torque limits (N·m).
        velocity_rad_s: ``(J,)`` velocity limits (rad/s).
        missing: names of the joints without a motor in the table.
    """

    joint_names: tuple[str, ...]
    effort_n_m: np.ndarray
    velocity_rad_s: np.ndarray
    missing: tuple[str, ...]


def motor_limits(joint_names: tuple[str, ...]) -> MotorLimits:
    """The limits of ``joint_names`` from the table (module docstring)."""
    motors = [motor_of(name) for name in joint_names]
    nan = float("nan")
    return MotorLimits(
        joint_names=tuple(joint_names),
        effort_n_m=np.array([m.effort_n_m if m else nan for m in motors]),
        velocity_rad_s=np.array([m.velocity_rad_s if m else nan for m in motors]),
        missing=tuple(name for name, m in zip(joint_names, motors, strict=True) if m is None),
    )
