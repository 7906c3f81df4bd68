"""High-frequency filter: the share of joint-motion spectral energy above a cutoff frequency.

The spectrum is :mod:`beat2g1.motion.spectrum`'s (one definition, shared with the retarget report):
each joint's velocity (``signal = "velocity"``, default) or angle (``"position"``), mean removed, Hann
window (``window = "hann"``; ``"none"`` for a rectangular one), and

    energy_share = sum_j sum_{f_k > cutoff} P_j(f_k) / sum_j sum_k P_j(f_k)

Velocity is the default because it weights the spectrum by f^2: a 3-5 degree tremor at 10 Hz carries
more velocity energy than a 30 degree gesture at 1 Hz, while its share of *angle* energy is about 1 %.
The Hann window keeps the spectral leakage of slow motion (the clip's start and end do not match)
out of the high band.  Pooling over joints weights each joint by its energy, so numerical noise on
a still joint does not count.  Statistics: ``energy_share`` (0 for a still clip, or one with fewer
than 4 samples of the analysed signal: < 5 frames for velocities), ``worst_joint`` (the joint with
the most energy above the cutoff, ``""`` if none) and ``worst_joint_share`` (that joint's own share).
``cutoff_hz`` must be below the Nyquist frequency ``fps / 2``.
"""

from __future__ import annotations

import numpy as np

from beat2g1.motion.spectrum import band_energy
from filters.clip import ClipKinematics
from filters.config import ConfigError, Section
from filters.registry import Filter, Parameter
from filters.rules import Rule


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip spectral statistics (module docstring) under the ``[high_frequency]`` parameters."""
    fps, q = clip.fps, clip.motion.q
    if not section.cutoff_hz < fps / 2.0:
        raise ConfigError(f"high_frequency.cutoff_hz: expected a cutoff below the Nyquist frequency "
                          f"{fps / 2.0:g} Hz of this {fps:g} fps clip, got {section.cutoff_hz:g} Hz")
    out: dict[str, float | int | str] = {
        "high_frequency.energy_share": 0.0,
        "high_frequency.worst_joint": "",
        "high_frequency.worst_joint_share": 0.0,
    }
    high_j, total_j = band_energy(q, fps, section.cutoff_hz, section.signal, section.window)
    total = total_j.sum()
    # Below ~1e-20 (rad/s)^2 of total energy the clip is still (or too short: 0): round-off has no share.
    if total <= 1e-20 * q.shape[0]:
        return out
    worst = int(np.argmax(high_j))
    out["high_frequency.energy_share"] = float(high_j.sum() / total)
    if high_j[worst] > 1e-9 * total:
        out["high_frequency.worst_joint"] = clip.robot.joint_names[worst]
        out["high_frequency.worst_joint_share"] = float(high_j[worst] / total_j[worst])
    return out


FILTER = Filter(
    name="high_frequency",
    statistics=statistics,
    parameters=(
        Parameter(key="cutoff_hz", default=6.0, unit="Hz", minimum=1e-9,
                  why="above co-speech gesture strokes (0.5-5 Hz), below physiological tremor (8-12 Hz) and the "
                      "15 Hz Nyquist frequency of 30 fps motion"),
        Parameter(key="signal", default="velocity", unit="", choices=("velocity", "position"),
                  why="analyse joint velocities (weights the spectrum by f^2; joint angles hide small fast "
                      "jitter)"),
        Parameter(key="window", default="hann", unit="", choices=("hann", "none"),
                  why="Hann window, so that slow motion does not leak into the high band through the clip's "
                      "ends"),
    ),
    rules=(
        Rule(key="energy_share", default=0.25, unit="1",
             meaning="too much of the joint motion is above the cutoff frequency (jitter, tremor, noise)",
             why="a share of the energy: synthetic smooth gestures have < 1e-4 of their velocity energy above "
                 "6 Hz, a 3-5 "
                 "degree 9-13 Hz tremor on 4-6 arm joints 0.34-0.74 (on one joint alone 0.13-0.17: caught by "
                 "the jerk rule)"),
    ),
)
