"""Torque filter: joint torques and speeds against the G1's motors.

Per frame, from :func:`beat2g1.dynamics.physical_series`: joint torques ``tau = rnea(q, v, a) - J_c^T w``
with the contact wrenches ``w`` split between the feet in contact by a QP (unilateral, friction
pyramid of coefficient ``friction_mu``, centre of pressure inside each sole), and the ratios
``r_tj = |tau_tj| / tau_max_j``, ``s_tj = |v_tj| / v_max_j`` against the motor table
(:mod:`beat2g1.dynamics.motors`, mjlab 1.6.0's G1 constants).  Per clip of ``T`` frames:

* ``torque_peak_ratio = max_{t,j} r_tj`` and ``velocity_peak_ratio = max_{t,j} s_tj``;
* ``over_limit_share = |{t: max_j max(r_tj, s_tj) > 1}| / T`` (reported, not a rule: any frame over a
  limit already fails one of the two peak rules);
* ``worst_joint``: the joint of the largest ``max(r, s)``;
* ``unlimited_joints``: joints missing from the motor table (their ratios are NaN and not counted).
"""

from __future__ import annotations

import numpy as np

from beat2g1.dynamics import DynamicsConfig, physical_series
from filters.balance import dynamics_config
from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter, Parameter
from filters.rules import Rule

_DEFAULT = DynamicsConfig()


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip torque statistics (module docstring) under the ``[torque]`` parameters."""
    series = physical_series(clip.motion, dynamics_config(section), clip.robot, torques=True, poses=clip.poses)
    ratio = np.fmax(series.torque_ratio, series.velocity_ratio)          # (T, 29), NaN only where both are
    per_joint = np.nanmax(np.where(np.isnan(ratio), -np.inf, ratio), axis=0)
    worst = int(np.argmax(per_joint))
    over = (np.nan_to_num(ratio, nan=0.0) > 1.0).any(axis=1)
    return {
        "torque.torque_peak_ratio": float(np.nan_to_num(np.nanmax(series.torque_ratio, initial=0.0))),
        "torque.velocity_peak_ratio": float(np.nan_to_num(np.nanmax(series.velocity_ratio, initial=0.0))),
        "torque.over_limit_share": float(over.mean()),
        "torque.worst_joint": clip.robot.joint_names[worst] if np.isfinite(per_joint[worst]) else "",
        "torque.unlimited_joints": len(series.missing_joints),
    }


FILTER = Filter(
    name="torque",
    statistics=statistics,
    parameters=(
        Parameter(key="window_frames", default=_DEFAULT.window_frames, unit="frames", minimum=3,
                  why="the balance filter's Savitzky-Golay window (one derivative filter for both)"),
        Parameter(key="polynomial_order", default=_DEFAULT.polynomial_order, unit="", minimum=2,
                  why="the balance filter's polynomial order"),
        Parameter(key="friction_mu", default=_DEFAULT.friction_mu, unit="1", minimum=0.5,
                  why="rubber soles on a floor: mu 0.7-1.0 (physical-feasibility.md); 0.8, inscribed pyramid"),
    ),
    rules=(
        Rule(key="torque_peak_ratio", default=1.0, unit="1", meaning="a joint needs more torque than its motor's peak",
             why="the motor table's effort limits are peak torques (mjlab effort_limit); above 1 the reference "
                 "cannot be tracked.  Clean sample clips peak at 0.89 (an ankle pitch), the sustained lean at 0.72"),
        Rule(key="velocity_peak_ratio", default=1.0, unit="1",
             meaning="a joint moves faster than its motor's speed limit",
             why="the motor table's velocity limits (mjlab velocity_limit) on Savitzky-Golay speeds (no "
                 "single-frame spikes); the one speed check of the toolkit (joint_continuity bounds jumps "
                 "only).  Clean sample clips peak at 0.42, the fast_wrists take's 3.5 Hz hand flaps at 1.26-1.28"),
    ),
)
