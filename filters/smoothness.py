"""Smoothness filter: jerk of the world-space body positions, as the paper's Jerk metric defines it.

For body ``b`` at world position ``p_tb`` (m, from forward kinematics of the full floating-base
motion), with ``T`` frames at ``fps``:

    j_tb = | p_{t+3,b} - 3 p_{t+2,b} + 3 p_{t+1,b} - p_tb | fps^3      m/s^3,  t = 0..T-4

(third-order forward finite difference scaled by fps^3; metrics.md §1).  All 30 G1 bodies count.
Statistics: ``jerk_mean_m_s3`` (mean over all valid frame-body pairs: the paper's per-clip Jerk),
``jerk_p99_m_s3`` (99th percentile, linear interpolation) and ``jerk_max_m_s3``.  Clips shorter than
4 frames have no valid pair and report 0.
"""

from __future__ import annotations

import numpy as np

from beat2g1.motion.jerk import jerk_magnitudes
from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter
from filters.rules import Rule

PERCENTILE = 99.0


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip jerk statistics (module docstring); the filter has no parameters."""
    frames = clip.num_frames
    if frames < 4:
        return {"smoothness.jerk_mean_m_s3": 0.0, "smoothness.jerk_p99_m_s3": 0.0, "smoothness.jerk_max_m_s3": 0.0}
    jerk = jerk_magnitudes(clip.poses.positions, clip.fps).ravel()
    return {
        "smoothness.jerk_mean_m_s3": float(jerk.mean()),
        "smoothness.jerk_p99_m_s3": float(np.percentile(jerk, PERCENTILE)),
        "smoothness.jerk_max_m_s3": float(jerk.max()),
    }


FILTER = Filter(
    name="smoothness",
    statistics=statistics,
    rules=(
        Rule(key="jerk_mean_m_s3", default=150.0, unit="m/s^3", meaning="the motion is jerky on average",
             why="mean body jerk; synthetic smooth gestures (filters/synthetic.py) measure 10-13, the same with a "
                 "3-5 degree 9-13 Hz tremor on 4-6 arm joints 240-820"),
        Rule(key="jerk_p99_m_s3", default=800.0, unit="m/s^3", meaning="the motion has jerky bursts",
             why="99th-percentile body jerk; synthetic smooth gestures measure 73-105, the tremors above "
                 "1,200-4,400, a 3 degree 10 Hz tremor of one shoulder alone 2,400"),
    ),
)
