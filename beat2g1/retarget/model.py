"""The MuJoCo model the IK runs on: the G1 itself, or for the GMR preset the G1 with GMR's additions."""

from __future__ import annotations

import functools

import mujoco

from beat2g1.retarget.config import RetargetConfig
from beat2g1.robot import G1

#: GMR's ``g1_mocap_29dof.xml`` adds a toe body 0.1 m forward and 0.02 m below each ``ankle_roll_link``.
GMR_TOE_OFFSET = (0.1, 0.0, -0.02)


@functools.cache
def ik_model(robot: G1, config: RetargetConfig) -> mujoco.MjModel:
    """``robot.model`` unless ``config`` needs sites it lacks (GMR's toe links) or narrower joint ranges.

    The kinematics are unchanged: sites add no degrees of freedom, so qpos layouts are identical.
    """
    sites = sorted({t.body for t in config.tasks if t.frame_type == "site"})
    if not sites and not config.joint_ranges:
        return robot.model
    spec = mujoco.MjSpec.from_file(str(robot.asset.mjcf_path))
    for name in sites:
        side = name.split("_")[0]
        spec.body(f"{side}_ankle_roll_link").add_site(name=name, pos=list(GMR_TOE_OFFSET))
    for joint, low, high in config.joint_ranges:
        spec.joint(joint).range = [low, high]
    return spec.compile()
