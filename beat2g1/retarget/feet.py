"""Feet on the floor: planted feet held where they landed, and a pelvis height the robot's legs can reach.

Holding a foot (per foot, over each run of planted frames ``[a, b)`` of the subject):

* weight ``w_t``: 1 on the run, except its first ``n = blend_in_frames`` frames, ``(k + 1) / (n + 1)``;
  after the run ``1 - (k + 1) / (m + 1)`` for ``m = blend_out_frames`` frames (unless the next run starts);
* held pose: position ``(x_a, y_a, z_flat)`` and rotation ``Rz(psi_a)`` -- the free target's horizontal
  position and heading at landing, the sole flat on the floor (``z_flat`` = ankle height over a flat sole);
* target ``p_t = p_free + w_t (p_held - p_free)`` (horizontally ``p_held`` on the whole run),
  ``R_t = slerp(R_free, R_held, w_t)``; on the run the IK holds it as an equality constraint.  Off the run,
  the target's lowest sole point is kept above the floor by a smooth floor (softness ``sole_softness_m``;
  scaled by ``1 - w_t`` on the run, so a held sole stays exactly flat);
* a step (the frames between two planted runs of a foot, if the subject's foot rises by at least
  ``swing_min_lift_m`` or the other foot stays planted meanwhile; a body sliding on both feet is left
  sliding) lifts before it moves and lands before it stops: its sole is kept above
  ``swing_clearance_m sin^2(pi u)`` (``u`` = 0 .. 1 over the step: a smooth bump, so the lift adds no fast
  knee motion), and its horizontal path is the free target's, time-warped onto the frames where the sole
  (the subject's own lift or the bump) is at least ``swing_move_height_m`` high -- a quick lift, as in a
  kick, barely changes the timing; its rotation turns to the landing's flat heading while it comes down.
  So a robot foot does not move over the floor within the benchmark's 2 cm contact height, which is what
  C-Slide measures.

Pelvis height: for each foot ``f`` with hip ``h_f`` (relative to the pelvis), leg direction ``u_f`` and the
robot's reach ``d_f`` at the subject's (floored) knee flexion, the pelvis height that puts its ankle at
``z_flat`` above the point ``a_f`` it is held at (or its free target) is
``H_f = z_flat + sqrt(d_f^2 - r_f^2) - h_f,z`` with ``r_f`` the horizontal hip-to-``a_f`` distance.  On
frames with a planted foot the pelvis height is the smooth minimum
``-tau log sum_f exp(-H_f / tau)`` over those feet, so a planted foot is always reachable with the knee at
least at its floored flexion (near a straight knee 1 mm of pelvis height is ~0.05 rad of knee, so the height
must come from the same leg geometry the IK will meet); on frames with none (a jump, a slide) it is the
subject's scaled pelvis height plus the difference to it interpolated from the supported frames.  The result
is min-filtered and then Gaussian-smoothed (``pelvis_smoothing_frames``), so a foot joining or leaving the
support moves the pelvis over a few frames without asking any planted leg to over-extend.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, minimum_filter1d
from scipy.spatial.transform import Rotation
from scipy.special import logsumexp

from beat2g1.motion.contact import runs
from beat2g1.retarget.config import ContactSpec
from beat2g1.retarget.contacts import SubjectContacts
from beat2g1.rotations import heading, rotation_z


def hold_weights(planted: np.ndarray, spec: ContactSpec) -> tuple[np.ndarray, np.ndarray]:
    """``(w (T,), anchor (T,))``: hold weight per frame and the landing frame it refers to (-1: none)."""
    frames = planted.shape[0]
    weight, anchor = np.zeros(frames), np.full(frames, -1)
    start, stop = runs(planted)
    for a, b in zip(start.tolist(), stop.tolist(), strict=True):  # runs in order: a later one overrides
        n = min(spec.blend_in_frames, b - a)
        weight[a:b], anchor[a:b] = 1.0, a
        weight[a:a + n] = (np.arange(n) + 1.0) / (n + 1.0)
        end = min(b + spec.blend_out_frames, frames)
        weight[b:end] = 1.0 - (np.arange(end - b) + 1.0) / (spec.blend_out_frames + 1.0)
        anchor[b:end] = a
    return weight, anchor


def pelvis_height(legs, pelvis_xy: np.ndarray, subject_pelvis_z: np.ndarray, contacts: SubjectContacts,
                  scale: float, ankle_height: float, spec: ContactSpec) -> np.ndarray:
    """``(T,)`` pelvis target height (m, above the floor) from the legs (module docstring).

    ``legs`` holds per foot ``(hip (T, 3) relative to the pelvis, unit leg direction (T, 3), reach (T,))``.
    """
    heights, support = [], []
    for f, (hip, direction, reach) in enumerate(legs):
        hip_xy = pelvis_xy + hip[:, :2]
        planted = contacts.planted[:, f]
        free_xy = hip_xy + reach[:, None] * direction[:, :2]
        anchor = hold_weights(planted, spec)[1]
        at = np.where(planted[:, None], free_xy[np.maximum(anchor, 0)], free_xy)  # held where it landed
        r = np.minimum(np.linalg.norm(at - hip_xy, axis=1), 0.98 * reach)
        heights.append(ankle_height + np.sqrt(reach**2 - r**2) - hip[:, 2])
        support.append(planted)
    heights, support = np.stack(heights, axis=1), np.stack(support, axis=1)
    tau = spec.pelvis_softness_m
    supported = support.any(axis=1)
    subject = scale * (subject_pelvis_z - contacts.floor)
    if not supported.any():
        return subject
    with np.errstate(divide="ignore"):  # unsupported rows: log(0) -> +inf, replaced below
        lowest = -tau * logsumexp(np.where(support, -heights / tau, -np.inf), axis=1)
    frames = np.arange(subject.size)
    offset = np.interp(frames, frames[supported], (lowest - subject)[supported])
    height = np.where(supported, lowest, subject + offset)
    # A foot joining or leaving the support moves the minimum at once: widen each dip by the smoothing's reach
    # first, so the smoothed height stays below every planted foot's reach.
    width = 2 * int(np.ceil(2 * spec.pelvis_smoothing_frames)) + 1
    return gaussian_filter1d(minimum_filter1d(height, width, mode="nearest"), spec.pelvis_smoothing_frames,
                             mode="nearest")


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _shape_swings(free_xy: np.ndarray, rotation: np.ndarray, lowest: np.ndarray, planted: np.ndarray,
                  subject_clearance: np.ndarray, other_planted: np.ndarray, spec: ContactSpec
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps between two planted runs, lifted before they move (module docstring): ``(xy (T, 2), rotation
    (T, 3, 3), minimum sole clearance (T,))``; frames outside such steps keep ``free_xy`` and ``rotation``.
    ``lowest (T,)`` is the targets' lowest sole point height before the lift (m)."""
    xy, rotation, clearance = free_xy.copy(), rotation.copy(), np.zeros(len(free_xy))
    start, stop = runs(planted)
    frames = np.arange(len(free_xy), dtype=float)
    for b, c in zip(stop[:-1].tolist(), start[1:].tolist(), strict=True):  # release b, next landing c
        n = c - b + 1                                # frames b - 1 (last held) .. c (landing)
        stepping = subject_clearance[b:c].max() >= spec.swing_min_lift_m or other_planted[b:c].all()
        if n < 3 or not stepping:
            continue                                 # a flicker, or a body that slides on both feet: left as is
        t = frames[b - 1:c + 1]
        bump = spec.swing_clearance_m * np.sin(np.pi * (t - (b - 1)) / n) ** 2
        # The foot moves horizontally only while its sole (the subject's lift or the bump) is clear of the
        # floor: the step's path, time-warped onto the frames between the first and last such frame.
        clear = np.flatnonzero(np.maximum(lowest[b - 1:c + 1], bump)[1:-1] >= spec.swing_move_height_m) + 1
        first, last = (clear[0], clear[-1]) if clear.size else (n // 2, n // 2)
        warp = np.clip((np.arange(n + 1) - (first - 1)) / (last - first + 1), 0.0, 1.0)
        path = np.column_stack([np.interp((b - 1) + warp * n, frames, free_xy[:, d]) for d in range(2)])
        drift = xy[b - 1] - free_xy[b - 1]          # where the held foot is, against its free target
        xy[b:c] = (path + (1.0 - warp)[:, None] * drift)[1:-1]
        clearance[b:c] = bump[1:-1]
        fall = _smoothstep((c - t) / max(1, n - last))  # turn to the landing heading while coming down
        landing = rotation_z(heading(rotation[c]))
        relative = Rotation.from_matrix(np.swapaxes(rotation[b:c], 1, 2) @ landing).as_rotvec()
        rotation[b:c] = rotation[b:c] @ Rotation.from_rotvec(relative * (1.0 - fall[1:-1])[:, None]).as_matrix()
    return xy, rotation, clearance


def hold_planted_feet(position: np.ndarray, rotation: np.ndarray, planted: np.ndarray, subject_clearance: np.ndarray,
                      other_planted: np.ndarray, sole_points: np.ndarray, ankle_height: float, spec: ContactSpec
                      ) -> tuple[np.ndarray, np.ndarray]:
    """One foot's targets ``(position (T, 3), rotation (T, 3, 3))`` from its free targets; the IK holds them
    exactly on the ``planted`` frames.

    ``subject_clearance (T,)`` is the subject's foot height over its planted height (m), ``other_planted (T,)``
    the other foot's contact; ``sole_points (N, 3)`` are the foot's sole points in its own frame (module
    docstring).
    """
    weight, anchor = hold_weights(planted, spec)
    at = np.maximum(anchor, 0)
    held_position = np.column_stack([position[at, :2], np.full(at.size, ankle_height)])
    held_rotation = rotation_z(heading(rotation[at]))
    out_position = position + weight[:, None] * (held_position - position)
    out_position[planted, :2] = held_position[planted, :2]  # held from landing on; height and tilt blend in
    relative = Rotation.from_matrix(np.swapaxes(rotation, 1, 2) @ held_rotation).as_rotvec()
    out_rotation = rotation @ Rotation.from_rotvec(relative * weight[:, None]).as_matrix()
    lowest = out_position[:, 2] + np.einsum("tj,nj->tn", out_rotation[:, 2, :], sole_points).min(axis=1)
    out_position[:, :2], out_rotation, clearance = _shape_swings(out_position[:, :2], out_rotation, lowest, planted,
                                                                 subject_clearance, other_planted, spec)
    lowest = out_position[:, 2] + np.einsum("tj,nj->tn", out_rotation[:, 2, :], sole_points).min(axis=1)
    tau = spec.sole_softness_m
    # Smooth max(clearance - lowest, 0): off the held frames the sole stays above the floor (and the step height).
    free = np.where(planted, 1.0 - weight, 1.0)  # a held sole stays exactly flat, a released one is lifted
    out_position[:, 2] += free * tau * np.logaddexp(0.0, (clearance - lowest) / tau)
    return out_position, out_rotation
