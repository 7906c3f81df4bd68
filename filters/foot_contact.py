"""Foot-contact filter: feet through the ground, robot floating, and planted feet sliding.

Inputs are the sole points ``s_tfk`` (m, world frame; foot ``f`` in {left, right}, ``k`` = 14 points
outlining each sole, see :mod:`beat2g1.robot.g1`) of every frame ``t``; the ground is ``z = 0``.

* **Penetration**: ``lowest_sole_z_m = min_{t,f,k} z_tfk`` and ``penetration_m = max(0, -lowest)``.
* **Floating**: foot height ``h_tf = min_k z_tfk``; frame ``t`` floats when neither foot is within
  the contact height, ``min_f h_tf > contact_height_m``.  ``float_frames`` counts them,
  ``longest_float_frames``/``longest_float_s`` is the longest run of consecutive floating frames.
* **Sliding** (metrics.md §1, C-Slide): horizontal sole-point speed ``v_tfk = |d(x, y)/dt|`` (central
  differences, m/s) and foot speed ``v_tf = max_k v_tfk``.  Foot ``f`` is in contact at ``t`` when
  ``h_tf <= contact_height_m`` and ``v_tf <= contact_speed_m_s``; a contact interval is a run of at
  least ``min_contact_frames`` contact frames of one foot.  ``slide_mean_m_s`` is the maximum foot
  speed within each interval, averaged over all intervals of both feet; ``slide_max_m_s`` the
  largest; ``contact_intervals`` their number (0 intervals: both 0.0).

The contact detector's speed threshold is deliberately high (it only separates a swinging foot from a
planted one): a speed threshold at the level of the sliding one wants to measure would hide the
sliding it measures.
"""

from __future__ import annotations

import numpy as np

from filters.clip import ClipKinematics
from filters.config import FilterConfig
from filters.rules import Rule

RULES = (
    Rule("foot_contact", "penetration_m", "foot_contact.penetration_m", "m",
         "a sole point goes below the ground"),
    Rule("foot_contact", "longest_float_s", "foot_contact.longest_float_s", "s",
         "both feet are off the ground for too long (the robot floats)"),
    Rule("foot_contact", "slide_mean_m_s", "foot_contact.slide_mean_m_s", "m/s",
         "planted feet slide over the ground"),
)


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) indices of the runs of True in a 1-D boolean array."""
    edges = np.diff(np.concatenate([[0], mask.view(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def statistics(clip: ClipKinematics, config: FilterConfig) -> dict[str, float | int | str]:
    """Per-clip foot-contact statistics (module docstring) under ``config.foot_contact``."""
    section = config.foot_contact
    fps = clip.fps
    soles = clip.poses.sole_points                                 # (T, 2, K, 3)
    z = soles[..., 2]
    lowest = float(z.min())
    height = z.min(axis=2)                                         # (T, 2)
    floating = height.min(axis=1) > section.contact_height_m
    starts, stops = runs(floating)
    longest = int((stops - starts).max(initial=0))
    if clip.num_frames >= 2:
        velocity = np.gradient(soles[..., :2], 1.0 / fps, axis=0)
        foot_speed = np.sqrt(np.einsum("tfki,tfki->tfk", velocity, velocity)).max(axis=2)  # (T, 2)
    else:
        foot_speed = np.zeros(height.shape)
    contact = (height <= section.contact_height_m) & (foot_speed <= section.contact_speed_m_s)
    peaks = []
    for foot in range(2):
        start, stop = runs(contact[:, foot])
        long_enough = stop - start >= section.min_contact_frames
        start, stop = start[long_enough], stop[long_enough]
        if start.size:
            # Max speed of each interval: reduceat over [start_i, next boundary), boundaries interleaved.
            bounds = np.column_stack([start, stop]).ravel()
            peaks.append(np.maximum.reduceat(np.r_[foot_speed[:, foot], 0.0], bounds)[::2])
    peaks_all = np.concatenate(peaks) if peaks else np.zeros(0)
    return {
        "foot_contact.contact_height_m": section.contact_height_m,
        "foot_contact.contact_speed_m_s": section.contact_speed_m_s,
        "foot_contact.min_contact_frames": section.min_contact_frames,
        "foot_contact.lowest_sole_z_m": lowest,
        "foot_contact.penetration_m": max(0.0, -lowest),
        "foot_contact.float_frames": int(floating.sum()),
        "foot_contact.longest_float_frames": longest,
        "foot_contact.longest_float_s": longest / fps,
        "foot_contact.contact_intervals": int(peaks_all.size),
        "foot_contact.slide_mean_m_s": float(peaks_all.mean()) if peaks_all.size else 0.0,
        "foot_contact.slide_max_m_s": float(peaks_all.max(initial=0.0)),
    }
