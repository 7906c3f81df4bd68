"""Joint-limit filter: how far, and how often, joint angles leave or approach their position limits.

For joint ``j`` with limits ``[l_j, u_j]`` (rad, from the MJCF) and angle ``q_tj``:

    violation_tj = max(l_j - q_tj, q_tj - u_j, 0)                    (rad, 0 inside the limits)
    near_tj      = q_tj < l_j + margin  or  q_tj > u_j - margin      (within ``margin_rad`` of a limit, or past it)

Statistics per clip: ``max_violation_rad`` (max over frames and joints), ``worst_joint`` (its joint,
``""`` if none), ``violation_frames`` (frames with any violation > 0), ``near_limit_frames`` and
``near_limit_fraction`` (frames with any ``near``), and ``violation_rad.<joint>`` (max over frames,
per joint, all 29).
"""

from __future__ import annotations

import math

import numpy as np

from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter, Parameter
from filters.rules import Rule


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip joint-limit statistics (module docstring) under the ``[joint_limits]`` parameters."""
    margin = section.margin_rad
    robot, q = clip.robot, clip.motion.q
    lower, upper = robot.joint_lower, robot.joint_upper
    violation = np.maximum(np.maximum(lower - q, q - upper), 0.0)
    per_joint = violation.max(axis=0)
    near = ((q < lower + margin) | (q > upper - margin)).any(axis=1)
    worst = int(np.argmax(per_joint))
    out: dict[str, float | int | str] = {
        "joint_limits.max_violation_rad": float(per_joint[worst]),
        "joint_limits.worst_joint": robot.joint_names[worst] if per_joint[worst] > 0.0 else "",
        "joint_limits.violation_frames": int((violation > 0.0).any(axis=1).sum()),
        "joint_limits.near_limit_frames": int(near.sum()),
        "joint_limits.near_limit_fraction": float(near.mean()),
    }
    for name, value in zip(robot.joint_names, per_joint.tolist(), strict=True):
        out[f"joint_limits.violation_rad.{name}"] = value
    return out


FILTER = Filter(
    name="joint_limits",
    statistics=statistics,
    parameters=(
        Parameter(key="margin_rad", default=0.02, unit="rad", why='"near a limit" margin, about 1 degree'),
    ),
    rules=(
        Rule(key="max_violation_rad", default=0.01, unit="rad",
             meaning="a joint goes past its position limit by more than the tolerance",
             why="0.01 rad (0.6 degree) tolerates IK/solver round-off at a limit; more is an infeasible pose"),
        Rule(key="near_limit_fraction", default=math.inf, unit="1",
             meaning="joints sit within the margin of a limit in too large a share of the frames",
             why="a share of frames; off: resting near a limit is legal (e.g. knees near straight)"),
    ),
)
