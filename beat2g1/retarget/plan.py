"""The feet's plan: where each foot stands, when it lifts, travels and lands, and what the solve must hold.

A foot of the robot is, on every frame, in one of four phases (:data:`PHASES`):

* ``stance``: planted at its *anchor*, flat on the floor (``z`` = the ankle height over a flat sole) with the
  anchor's heading; all six rows of the foot task are held exactly (:class:`~beat2g1.retarget.problem.ClipProblem`);
* ``lift`` / ``land``: leaving or reaching an anchor vertically: ``x, y`` and the rotation held at the anchor, the
  height free (above the floor; its last lift frame and first landing frame already above ``travel_floor_m``);
* ``travel``: moving horizontally, every sole point above ``travel_floor_m`` (just above the benchmark's 2 cm
  contact band), so a foot never moves over the floor within the band.

Stances (:func:`plan_stances`) come from the subject's planted runs (:mod:`beat2g1.retarget.contacts`): the
anchor is the median of the foot's free target (the robot's leg along the subject's) over the run, with the
circular mean of its heading.  Two runs whose anchors lie within ``merge_distance_m`` / ``merge_yaw_rad`` of each
other are one stance if the subject's foot rises less than ``tap_height_m`` between them, else a vertical *tap*
(lift and land on the same anchor).  A step between two anchors lasts at least :func:`step_frames` (its travel no
jerkier than ``step_jerk_m_s3``), borrowed from the stances around it when the subject's is quicker.

Between stances (:func:`foot_targets`) the foot follows its free target, low-passed (Gaussian of
``swing_smoothing_frames``, position and rotation): its height is the larger (smooth
maximum, softness ``height_softness_m``) of the free target's and a plateau ``step_height_m`` (smootherstep rise
and fall over ``rise_frames``); it travels only over the frames whose height, and both neighbours', clear
``travel_floor_m`` (so even the central-difference speed of a foot within the band is zero), along the free
target's path (its shape, covered by arc length with a smootherstep's speed profile) bent to start and end on
the anchors; its heading
turns with the same progress, and mid-travel its orientation turns towards the free target's (the subject's
foot), back to flat for touch-down.  Before a clip's first stance and after its last, a foot already in the air
travels from (or to) where its free target is.  A foot with no stance in the whole clip follows its free target,
above ``travel_floor_m``.

Every position here is the ``ankle_roll_link`` origin of the robot in the targets' world (floor at ``z = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from beat2g1.motion.contact import runs
from beat2g1.rotations import heading, rotation_z

PHASES = ("stance", "lift", "travel", "land")
STANCE, LIFT, TRAVEL, LAND = range(len(PHASES))
#: Foot-task error rows held in each phase (translation x, y, z in the foot frame; rotation x, y, z).
HELD_ROWS = {STANCE: (0, 1, 2, 3, 4, 5), LIFT: (0, 1, 3, 4, 5), LAND: (0, 1, 3, 4, 5), TRAVEL: ()}


@dataclass(frozen=True)
class PlanSpec:
    """Feet-plan settings (module docstring), metres, radians and frames."""

    travel_floor_m: float = 0.023   # the benchmark's 2 cm contact band plus 3 mm, for every sole point
    step_height_m: float = 0.03     # the plateau a step's sole clears (above the floor bound, so not tight)
    rise_frames: int = 5            # a step's plateau rises and falls over this many frames (0.17 s: its jerk,
    #                                 60 h / T^3, is ~390 m/s^3 at 3 cm; a subject's own lift is usually quicker)
    min_step_frames: int = 14       # a step lasts at least 0.47 s ...
    step_jerk_m_s3: float = 300.0   # ... and long enough that its travel (a smootherstep of D metres over T s, peak
    #                                 jerk 60 D / T^3) stays below this: the subject's body-joint jerk p99 is 150-275
    min_stance_frames: int = 2      # a stance lent to a step keeps at least this many frames ...
    max_lent_frames: int = 5        # ... and lends at most this many (the robot's foot stays where the subject's is)
    merge_distance_m: float = 0.03  # anchors closer than this are the same place ...
    merge_yaw_rad: float = 0.26     # ... (15 degrees) ...
    tap_height_m: float = 0.03      # ... unless the subject lifts the foot this high between them (a tap)
    height_softness_m: float = 0.004
    swing_smoothing_frames: float = 2.0  # Gaussian sigma of the free targets a swing follows


@dataclass
class Stance:
    """Frames ``[start, stop)`` planted at ``xy (2,)`` m with heading ``yaw`` rad."""

    start: int
    stop: int
    xy: np.ndarray
    yaw: float


@dataclass(frozen=True)
class StancePlan:
    """A foot's stances, and how many planted runs were merged into the stance before them or became taps."""

    stances: tuple[Stance, ...]
    frames: int
    merged: int = 0
    taps: int = 0

    @property
    def mask(self) -> np.ndarray:
        """``(T,)`` bool: the foot is in stance."""
        out = np.zeros(self.frames, dtype=bool)
        for stance in self.stances:
            out[stance.start:stance.stop] = True
        return out

    @property
    def anchors(self) -> np.ndarray:
        """``(T, 2)`` the stance anchor's position on stance frames (NaN elsewhere)."""
        out = np.full((self.frames, 2), np.nan)
        for stance in self.stances:
            out[stance.start:stance.stop] = stance.xy
        return out


@dataclass(frozen=True)
class FootTargets:
    """One foot's targets over ``T`` frames.

    Attributes:
        position, rotation: ``(T, 3)`` m and ``(T, 3, 3)`` ankle targets.
        phase: ``(T,)`` int8 phase codes (:data:`PHASES`).
        held: ``(T, 6)`` bool foot-task error rows held exactly.
        floor: ``(T,)`` minimum sole-point height (m).
        steps: ``(S, 2)`` first and last frame of each step that travels; taps, merged: see :class:`StancePlan`.
    """

    position: np.ndarray
    rotation: np.ndarray
    phase: np.ndarray
    held: np.ndarray
    floor: np.ndarray
    steps: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    taps: int = 0
    merged: int = 0


def smootherstep(x: np.ndarray) -> np.ndarray:
    """``6x^5 - 15x^4 + 10x^3`` on [0, 1] (clipped): zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def _smooth_max(a: np.ndarray, b: np.ndarray, softness: float) -> np.ndarray:
    return b + softness * np.logaddexp(0.0, (a - b) / softness)


def _anchor(free_xy: np.ndarray, free_yaw: np.ndarray, start: int, stop: int) -> Stance:
    yaw = float(np.arctan2(np.sin(free_yaw[start:stop]).mean(), np.cos(free_yaw[start:stop]).mean()))
    return Stance(start, stop, np.median(free_xy[start:stop], axis=0), yaw)


def _close(a: Stance, b: Stance, spec: PlanSpec) -> bool:
    turn = abs(np.angle(np.exp(1j * (b.yaw - a.yaw))))
    return bool(np.linalg.norm(b.xy - a.xy) <= spec.merge_distance_m and turn <= spec.merge_yaw_rad)


def plan_stances(free_xy: np.ndarray, free_yaw: np.ndarray, planted: np.ndarray, lift: np.ndarray,
                 spec: PlanSpec) -> StancePlan:
    """A foot's stances (module docstring) from its free targets' horizontal positions ``free_xy (T, 2)`` and
    headings ``free_yaw (T,)``, the subject's ``planted (T,)`` frames and foot ``lift (T,)`` (m, scaled)."""
    start, stop = runs(planted)
    merged, taps = 0, 0
    kept: list[Stance] = []
    for a, b in zip(start.tolist(), stop.tolist(), strict=True):
        stance = _anchor(free_xy, free_yaw, a, b)
        if kept and _close(kept[-1], stance, spec):
            if lift[kept[-1].stop:a].max(initial=0.0) < spec.tap_height_m:
                kept[-1] = _anchor(free_xy, free_yaw, kept[-1].start, b)
                merged += 1
                continue
            taps += 1          # lifted and put down again where it was: the same anchor
            stance.xy, stance.yaw = kept[-1].xy, kept[-1].yaw
        kept.append(stance)
    for before, after in zip(kept[:-1], kept[1:], strict=True):
        if not _close(before, after, spec):
            _lend(before, after, spec)
    return StancePlan(tuple(kept), len(planted), merged, taps)


def step_frames(distance: float, spec: PlanSpec, fps: float = 30.0) -> int:
    """Frames a step of ``distance`` m needs: its travel ``T = (60 D / step_jerk)^(1/3)`` plus the lift and the
    landing (``rise_frames`` each), at least ``min_step_frames``."""
    travel = fps * (60.0 * distance / spec.step_jerk_m_s3) ** (1.0 / 3.0)
    return max(spec.min_step_frames, int(np.ceil(travel)) + 2 * spec.rise_frames)


def _lend(before: Stance, after: Stance, spec: PlanSpec) -> None:
    """Lengthen a step shorter than :func:`step_frames` with frames of the stances around it."""
    missing = step_frames(float(np.linalg.norm(after.xy - before.xy)), spec) - (after.start - before.stop)
    lent = [0, 0]
    while missing > 0:
        moved = False
        if before.stop - before.start > spec.min_stance_frames and lent[0] < spec.max_lent_frames:
            before.stop -= 1
            missing -= 1
            lent[0] += 1
            moved = True
        if missing > 0 and after.stop - after.start > spec.min_stance_frames and lent[1] < spec.max_lent_frames:
            after.start += 1
            missing -= 1
            lent[1] += 1
            moved = True
        if not moved:
            return


def _plateau(count: int, rise: int, rises: bool, falls: bool) -> np.ndarray:
    """``(count,)`` in [0, 1]: smootherstep up over ``rise`` frames (if ``rises``), 1, down (if ``falls``)."""
    k = np.arange(count, dtype=float)
    up = smootherstep((k + 1.0) / (rise + 1.0)) if rises else np.ones(count)
    down = smootherstep((count - k) / (rise + 1.0)) if falls else np.ones(count)
    return np.minimum(up, down)


def foot_targets(plan: StancePlan, free_position: np.ndarray, free_rotation: np.ndarray, ankle_height: float,
                 spec: PlanSpec) -> FootTargets:
    """One foot's targets (module docstring) from its stances and its free targets ``(T, 3)``, ``(T, 3, 3)``."""
    frames = plan.frames
    # The free target carries the subject's mocap noise (1-3 mm, amplified ~27,000x in a jerk): swings follow it
    # low-passed (a Gaussian of ``swing_smoothing_frames``), its rotation as a rotation vector relative to flat.
    free_position = gaussian_filter1d(free_position, spec.swing_smoothing_frames, axis=0, mode="nearest")
    free_yaw = np.unwrap(heading(free_rotation))
    flat = rotation_z(free_yaw)
    relative = Rotation.from_matrix(np.swapaxes(flat, 1, 2) @ free_rotation).as_rotvec()
    free_yaw = gaussian_filter1d(free_yaw, spec.swing_smoothing_frames, mode="nearest")
    relative = gaussian_filter1d(relative, spec.swing_smoothing_frames, axis=0, mode="nearest")
    free_rotation = rotation_z(free_yaw) @ Rotation.from_rotvec(relative).as_matrix()
    free_height = np.maximum(free_position[:, 2] - ankle_height, 0.0)     # its sole's height, the foot flat
    position = np.empty((frames, 3))
    position[:, :2] = free_position[:, :2]
    height = _smooth_max(free_height, np.full(frames, spec.step_height_m), spec.height_softness_m)
    yaw = free_yaw.copy()
    tilt = np.ones(frames)                 # 0: flat with its heading, 1: the free target's orientation
    phase = np.full(frames, TRAVEL, dtype=np.int8)
    floor = np.full(frames, spec.travel_floor_m)
    steps = []
    stances = plan.stances
    for stance in stances:
        cut = slice(stance.start, stance.stop)
        phase[cut], position[cut, :2], yaw[cut], height[cut], tilt[cut], floor[cut] = \
            STANCE, stance.xy, stance.yaw, 0.0, 0.0, 0.0
    if stances:
        bounds = [(None, stances[0])] + list(zip(stances[:-1], stances[1:], strict=True)) + [(stances[-1], None)]
        for before, after in bounds:
            first = before.stop if before is not None else 0
            last = after.start if after is not None else frames              # swing frames [first, last)
            if last <= first:
                continue
            cut = slice(first, last)
            if before is not None and after is not None and _close(before, after, spec):  # a tap: straight up
                phase[cut], position[cut, :2], yaw[cut] = LIFT, before.xy, before.yaw
                height[cut], tilt[cut], floor[cut] = free_height[cut], 0.0, 0.0
                continue
            travel = _swing(first, last, before, after, free_position, free_yaw, free_height, position, yaw,
                            height, tilt, phase, floor, spec)
            if travel is not None:
                steps.append(travel)
    position[:, 2] = ankle_height + height
    flat = rotation_z(yaw)
    relative = Rotation.from_matrix(np.swapaxes(flat, 1, 2) @ free_rotation).as_rotvec()
    rotation = flat @ Rotation.from_rotvec(relative * tilt[:, None]).as_matrix()
    held = np.zeros((frames, 6), dtype=bool)
    for code, rows in HELD_ROWS.items():
        held[np.ix_(phase == code, list(rows))] = True
    return FootTargets(position, rotation, phase, held, floor, np.array(steps, dtype=int).reshape(-1, 2),
                       plan.taps, plan.merged)


def _swing(first, last, before, after, free_position, free_yaw, free_height, position, yaw, height, tilt, phase,
           floor, spec: PlanSpec):
    """Shape the swing frames ``[first, last)`` between stances ``before`` and ``after`` (None at a clip end)."""
    count = last - first
    local = np.arange(count, dtype=float)
    # The plateau rises and falls at a clip's ends too: a foot the subject puts down as the clip ends (too briefly to
    # count as planted) comes down with it, and stays where it is while within the band.
    bump = spec.step_height_m * _plateau(count, spec.rise_frames, True, True)
    lifted = _smooth_max(free_height[first:last], bump, spec.height_softness_m)
    above = lifted >= spec.travel_floor_m + 1e-4
    # Horizontal motion only between frames that, with both neighbours, clear the band (stance frames count as
    # within it, the clip's ends as clear).
    padded = np.concatenate([[before is None], above, [after is None]])
    moving = np.flatnonzero(padded[:-2] & padded[1:-1] & padded[2:])
    cut = slice(first, last)
    start_xy = before.xy if before is not None else free_position[first, :2]
    start_yaw = before.yaw if before is not None else free_yaw[first]
    if moving.size < 2:                    # too short to clear the band: lift and land where it stands
        phase[cut], position[cut, :2], yaw[cut] = LIFT, start_xy, start_yaw
        height[cut], tilt[cut], floor[cut] = np.maximum(free_height[cut], 0.0), 0.0, 0.0
        return None
    m1, m2 = int(moving[0]), int(moving[-1])
    progress = smootherstep((local - m1) / (m2 - m1))
    end_xy = after.xy if after is not None else free_position[last - 1, :2]
    end_yaw = after.yaw if after is not None else free_yaw[last - 1]
    # The free path's shape, by arc length: the foot covers it with the smootherstep's speed profile (the subject's
    # own timing within the swing, often a quick flick, would come back as jerk), bent to start at one anchor and
    # end at the other.
    free_xy = free_position[cut, :2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(free_xy, axis=0), axis=1))])
    if arc[-1] > 1e-9:
        along = (arc + 1e-12 * local) / (arc[-1] + 1e-12 * local[-1])   # strictly increasing for interp
        path = np.column_stack([np.interp(progress, along, free_xy[:, d]) for d in range(2)])
    else:
        path = np.repeat(free_xy[:1], count, axis=0)
    position[cut, :2] = (path + (1.0 - progress)[:, None] * (start_xy - free_xy[0])
                         + progress[:, None] * (end_xy - free_xy[-1]))
    yaw[cut] = start_yaw + progress * np.angle(np.exp(1j * (end_yaw - start_yaw)))
    height[cut] = lifted
    tilt[cut] = np.sin(np.pi * progress) ** 2          # flat at lift-off and touch-down, the subject's mid-air
    # Frames m1 .. m2 travel; the lift ends (the landing starts) on a frame already clear of the band with x, y and
    # the rotation still held, so the central-difference speed of every frame within the band is exactly zero.
    codes = np.full(count, TRAVEL, dtype=np.int8)
    clear = np.zeros(count, dtype=bool)
    clear[m1:m2 + 1] = True
    if before is not None:
        codes[:m1] = LIFT
        clear[max(m1 - 1, 0)] = True
    if after is not None:
        codes[m2 + 1:] = LAND
        clear[min(m2 + 1, count - 1)] = True
    phase[cut] = codes
    floor[cut] = np.where(clear, spec.travel_floor_m, 0.0)
    return first, last - 1
