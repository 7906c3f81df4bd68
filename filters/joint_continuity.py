"""Joint-continuity filter: discontinuities (per-frame jumps) and excessive speeds of the configuration.

With ``T`` frames at ``fps`` frames per second:

    jump_tj  = |q_{t+1,j} - q_tj|                                   rad/frame, t = 0..T-2
    speed_tj = |q_{t+1,j} - q_{t-1,j}| fps / 2  (central difference; one-sided at the ends)   rad/s
    root jump_t = |p_{t+1} - p_t|                                    m/frame (pelvis position)
    root turn_t = 2 acos(|<quat_t, quat_{t+1}>|)                     rad/frame (pelvis rotation angle)

A single-frame glitch shows in ``max_jump_rad`` at full size (the central speed halves it); sustained
fast motion shows in ``max_speed_rad_s``, which no rule bounds by default: whether a joint is too fast for
the robot is the torque filter's question (each joint against its own motor's velocity limit), this
filter's is whether the configuration is continuous at all.  Statistics: ``max_jump_rad``, ``jump_joint``,
``jump_frame`` (the frame the jump lands on), ``max_speed_rad_s``, ``speed_joint``,
``root_max_jump_m``, ``root_max_turn_rad``.  A one-frame clip has all zeros.
"""

from __future__ import annotations

import math

import numpy as np

from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter
from filters.rules import Rule


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip continuity statistics (module docstring); the filter has no parameters."""
    motion, names = clip.motion, clip.robot.joint_names
    q = motion.q
    if motion.num_frames < 2:
        return {"joint_continuity.max_jump_rad": 0.0, "joint_continuity.jump_joint": "",
                "joint_continuity.jump_frame": -1, "joint_continuity.max_speed_rad_s": 0.0,
                "joint_continuity.speed_joint": "", "joint_continuity.root_max_jump_m": 0.0,
                "joint_continuity.root_max_turn_rad": 0.0}
    jump = np.abs(np.diff(q, axis=0))
    t, j = np.unravel_index(int(np.argmax(jump)), jump.shape)
    speed = np.abs(np.gradient(q, 1.0 / motion.fps, axis=0))
    sj = int(np.argmax(speed.max(axis=0)))
    root_jump = np.linalg.norm(np.diff(motion.root_pos, axis=0), axis=1)
    dots = np.abs(np.einsum("ti,ti->t", motion.root_quat_wxyz[1:], motion.root_quat_wxyz[:-1]))
    turn = 2.0 * np.arccos(np.minimum(dots, 1.0))
    return {
        "joint_continuity.max_jump_rad": float(jump[t, j]),
        "joint_continuity.jump_joint": names[j],
        "joint_continuity.jump_frame": int(t + 1),
        "joint_continuity.max_speed_rad_s": float(speed[:, sj].max()),
        "joint_continuity.speed_joint": names[sj],
        "joint_continuity.root_max_jump_m": float(root_jump.max()),
        "joint_continuity.root_max_turn_rad": float(turn.max()),
    }


FILTER = Filter(
    name="joint_continuity",
    statistics=statistics,
    rules=(
        Rule(key="max_jump_rad", default=1.25, unit="rad/frame",
             meaning="a joint angle jumps between two frames (a glitch)",
             why="a discontinuity, not a motion: no G1 motor turns a joint this far in one frame (the fastest, "
                 "37 rad/s, turns 1.23 rad at 30 fps); the sample's retargeting flips (beyond_reach) jump "
                 "1.6-1.9, its clean takes at most 0.31, its too-fast hand flaps (fast_wrists) 0.92-0.96 and a "
                 "real kick (PHUMA) 0.86: "
                 "continuous motion that is only too fast for its joint's motor is the torque filter's "
                 "(velocity_peak_ratio, each joint against its own motor)"),
        Rule(key="max_speed_rad_s", default=math.inf, unit="rad/s",
             meaning="a joint moves faster than this (any joint, central difference)",
             why="off (inf): speed against the robot's motors is the torque filter's velocity_peak_ratio, each "
                 "joint against its own motor's limit (one motor table); a single-frame glitch shows at full "
                 "size in max_jump_rad and only halved here.  The statistic stays for ablations"),
        Rule(key="root_max_jump_m", default=0.1, unit="m/frame", meaning="the pelvis teleports between two frames",
             why="the pelvis of a standing speaker never moves 3 m/s (0.1 m at 30 fps)"),
        Rule(key="root_max_turn_rad", default=0.5, unit="rad/frame",
             meaning="the pelvis orientation flips between two frames",
             why="0.5 rad of base rotation in one frame (15 rad/s) is an orientation flip"),
    ),
)
