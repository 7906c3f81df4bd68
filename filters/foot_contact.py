"""Foot-contact filter: feet through the ground, robot floating, and planted feet sliding.

Inputs are the sole points ``s_tfk`` (m, world frame; foot ``f`` in {left, right}, ``k`` = 14 points
outlining each sole, see :mod:`beat2g1.robot.g1`) of every frame ``t``; the ground is ``z = 0``.

* **Penetration**: ``lowest_sole_z_m = min_{t,f,k} z_tfk`` and ``penetration_m = max(0, -lowest)``.
* **Floating**: foot height ``h_tf = min_k z_tfk``; frame ``t`` floats when neither foot is within
  the contact height, ``min_f h_tf > contact_height_m``.  ``float_frames`` counts them,
  ``longest_float_frames``/``longest_float_s`` is the longest run of consecutive floating frames.
* **Sliding** (metrics.md §1, C-Slide) with the core's detector (:mod:`beat2g1.motion.contact`, the
  benchmark uses the same one): ``slide_mean_m_s`` is the maximum foot speed within each contact
  interval, averaged over all intervals of both feet; ``slide_max_m_s`` the largest;
  ``contact_intervals`` their number (0 intervals: both 0.0).
"""

from __future__ import annotations

from beat2g1.motion.contact import ContactDetector, foot_heights, runs, sliding_peaks
from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter, Parameter
from filters.rules import Rule


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip foot-contact statistics (module docstring) under the ``[foot_contact]`` parameters."""
    fps = clip.fps
    soles = clip.poses.sole_points                                 # (T, 2, K, 3)
    lowest = float(soles[..., 2].min())
    height = foot_heights(soles)                                   # (T, 2)
    floating = height.min(axis=1) > section.contact_height_m
    starts, stops = runs(floating)
    longest = int((stops - starts).max(initial=0))
    detector = ContactDetector(height_m=section.contact_height_m, speed_m_s=section.contact_speed_m_s,
                               min_frames=section.min_contact_frames)
    peaks_all = sliding_peaks(soles, fps, detector)
    return {
        "foot_contact.lowest_sole_z_m": lowest,
        "foot_contact.penetration_m": max(0.0, -lowest),
        "foot_contact.float_frames": int(floating.sum()),
        "foot_contact.longest_float_frames": longest,
        "foot_contact.longest_float_s": longest / fps,
        "foot_contact.contact_intervals": int(peaks_all.size),
        "foot_contact.slide_mean_m_s": float(peaks_all.mean()) if peaks_all.size else 0.0,
        "foot_contact.slide_max_m_s": float(peaks_all.max(initial=0.0)),
    }


FILTER = Filter(
    name="foot_contact",
    statistics=statistics,
    parameters=(
        Parameter(key="contact_height_m", default=0.02, unit="m",
                  why="a foot is on the ground when its lowest sole point is within 2 cm (a planted G1 foot of a "
                      "canonicalised clip is within a few mm; GMD uses 5 cm for human joints)"),
        Parameter(key="contact_speed_m_s", default=1.0, unit="m/s",
                  why="a foot moving faster than 1 m/s is swinging, not sliding (the detector must not hide "
                      "sliding)"),
        Parameter(key="min_contact_frames", default=3, unit="frames", minimum=1,
                  why="contact intervals shorter than 3 frames (0.1 s) are touch-downs during a swing"),
    ),
    rules=(
        Rule(key="penetration_m", default=0.01, unit="m", meaning="a sole point goes below the ground",
             why="1 cm below the ground; canonicalised clips have their lowest sole point at 0"),
        Rule(key="longest_float_s", default=0.5, unit="s",
             meaning="both feet are off the ground for too long (the robot floats)",
             why="a co-speech speaker stands; both feet off the ground for 0.5 s is a retargeting error"),
        Rule(key="slide_mean_m_s", default=0.2, unit="m/s", meaning="planted feet slide over the ground",
             why="4x the paper's human-retargeted C-Slide (0.050 m/s), above its generative baselines (0.16)"),
    ),
)
