"""The pelvis height a robot's legs can reach: planted feet flat on the floor with the subject's knee bend.

For each foot ``f`` with hip ``h_f`` (relative to the pelvis), leg direction ``u_f`` and the robot's reach ``d_f``
at the subject's (floored) knee flexion, the pelvis height that puts its ankle at ``z_flat`` (the ankle height over
a flat sole) above its stance anchor ``a_f`` (:mod:`beat2g1.retarget.plan`) is
``H_f = z_flat + sqrt(d_f^2 - r_f^2) - h_f,z`` with ``r_f`` the horizontal hip-to-``a_f`` distance.  On frames
with a foot in stance the pelvis height is the smooth minimum ``-tau log sum_f exp(-H_f / tau)`` over those feet,
so a planted foot is always reachable with the knee at least at its floored flexion (near a straight knee 1 mm
of pelvis height is ~0.05 rad of knee, so the height must come from the same leg geometry the IK will meet); on
frames with none (both feet in the air) it is the subject's scaled pelvis height plus the difference to it
interpolated from the supported frames.  A foot in the air caps the height the same way at its own target
(``swing``): the subject's swing foot, lifted clear of the contact band or bent onto its next anchor, can lie
beyond the robot's straighter leg (measured on the real BEAT2 take: 1-2.5 cm out of reach for a second, and the
foot snapped onto its anchor at touch-down), so the pelvis comes down a little instead, ``swing_pelvis_drop_m``
at most (a foot further out, a kick or a split, is the IK's to trade off).  The result is
min-filtered and then Gaussian-smoothed
(``pelvis_smoothing_frames``), so a foot joining or leaving the support moves the pelvis over a few frames
without asking any planted leg to over-extend.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, minimum_filter1d
from scipy.special import logsumexp

from beat2g1.retarget.config import ContactSpec


def pelvis_height(legs, pelvis_xy: np.ndarray, subject_pelvis_z: np.ndarray, stance: np.ndarray,
                  anchors: np.ndarray, scale: float, ankle_height: float, spec: ContactSpec,
                  swing: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``(T,)`` pelvis target height (m, above the floor) from the legs (module docstring).

    Args:
        legs: per foot ``(hip (T, 3) relative to the pelvis, unit leg direction (T, 3), reach (T,))``.
        pelvis_xy: ``(T, 2)`` the pelvis target's horizontal path.
        subject_pelvis_z: ``(T,)`` the subject's pelvis height above its floor (m).
        stance: ``(T, 2)`` bool, foot in stance; anchors: ``(T, 2, 2)`` its anchor's horizontal position.
        scale: robot / subject pelvis height ratio.
        swing: ``(feet (T, 2, 3) ankle targets, (T, 2) bool the foot in the air)``, or None.
    """

    def reachable(f: int, xy: np.ndarray, ankle_z: np.ndarray | float) -> np.ndarray:
        """The highest pelvis that reaches an ankle at ``xy (T, 2)``, ``ankle_z`` with leg ``f``."""
        hip, _, reach = legs[f]
        r = np.minimum(np.linalg.norm(xy - (pelvis_xy + hip[:, :2]), axis=1), 0.98 * reach)
        return ankle_z + np.sqrt(reach**2 - r**2) - hip[:, 2]

    heights = np.stack([reachable(f, anchors[:, f], ankle_height) for f in range(len(legs))], axis=1)
    tau = spec.pelvis_softness_m
    supported = stance.any(axis=1)
    subject = scale * subject_pelvis_z
    if not supported.any():
        if swing is None:
            return subject
        height = subject
    else:
        with np.errstate(divide="ignore"):  # unsupported rows: log(0) -> +inf, replaced below
            lowest = -tau * logsumexp(np.where(stance, -heights / tau, -np.inf), axis=1)
        frames = np.arange(subject.size)
        offset = np.interp(frames, frames[supported], (lowest - subject)[supported])
        height = np.where(supported, lowest, subject + offset)
    if swing is not None:
        feet, airborne = swing
        for f, (hip, _, reach) in enumerate(legs):
            # Only where a lower pelvis helps: a foot out of horizontal reach (a kick) is left to the IK.
            within = np.linalg.norm(feet[:, f, :2] - (pelvis_xy + hip[:, :2]), axis=1) < 0.98 * reach
            cap = np.maximum(reachable(f, feet[:, f, :2], feet[:, f, 2]), height - spec.swing_pelvis_drop_m)
            height = np.where(airborne[:, f] & within, np.minimum(height, cap), height)
    # A foot joining or leaving the support moves the minimum at once: widen each dip by the smoothing's reach
    # first, so the smoothed height stays below every planted foot's reach.
    width = 2 * int(np.ceil(2 * spec.pelvis_smoothing_frames)) + 1
    return gaussian_filter1d(minimum_filter1d(height, width, mode="nearest"), spec.pelvis_smoothing_frames,
                             mode="nearest")
