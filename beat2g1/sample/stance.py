"""The lower body of a standing speaker: planted feet, weight shifts, real steps and a dip, legs by two-bone IK.

World frame: BEAT2's Y-up world, floor at ``y = 0`` (metres), a foot's ground position is the ``(x, z)`` of
its ankle joint.  All rotations are SMPL-X local rotations in the rest (T-pose) frame (Y up, facing +z,
subject's left = +x).  A take is planned first (:func:`plan_stance`, a few random draws) and then evaluated
on every frame at once (:func:`stance_motion`, vectorised):

* **feet**: each foot is planted (fixed ankle position, flat, fixed heading) except during its steps.  A
  step of foot ``f`` over ``s = (t - lift) / (land - lift)`` in [0, 1] moves the ankle on a lift-and-place
  arc: ground position ``start + (end - start) q(s)`` with the minimum-jerk ramp ``q(s) = 10 s^3 - 15 s^4
  + 6 s^5``, height ``h_ankle + lift b(s)`` with the bump ``b(s) = 64 s^3 (1 - s)^3`` (peak 1 at s = 1/2;
  zero velocity and acceleration at both ends), heading ``psi_0 + dpsi q(s)`` and a toe-up pitch
  ``pitch b(s)``;
* **weight**: the share ``w(t)`` of the weight on the left foot moves by minimum-jerk transitions (slow
  idle shifts between 0.3 and 0.7; onto the stance foot, 0.72-0.82, before a step; back to 0.4-0.6 over
  the new support after it).  The pelvis joint stands over ``w L(t) + (1 - w) R(t)`` (the two ankles'
  ground positions) plus postural sway (two sinusoids per horizontal axis, body frame, 3-6 mm each);
* **lean** (the ``sustained_lean`` defect only, :class:`Lean`): the pelvis target moves ``forward`` m along
  the body's forward axis by a minimum-jerk ramp and stays there; the legs' IK follows with the feet planted
  and flat, so the whole body tilts forward from the ankles and its centre of mass passes the toes;
* **raised foot** (the ``one_leg_stance`` defect only, :class:`RaisedFoot`): one ankle rises ``height`` m above
  its planted spot by a minimum-jerk ramp and stays up to the end of the take, while the weight shifts keep the
  pelvis between the two feet, as if the raised foot rested on a prop the capture does not see (a step, a
  chair's rung): the body stands on one foot with its centre of mass half a stance width beside it;
* **pelvis orientation**: ``R_p = R_y(psi) R_z(gamma) R_x(theta)``: heading ``psi`` = mean of the feet's
  headings; roll ``gamma`` lowers the hip of the leg that has farther to reach, taking up 75 % of the two
  legs' difference (so both knees stay near straight when the weight is on one foot, the loaded one a
  little straighter), soft-clipped at 4.6 degrees (``0.08 tanh(x / 0.08)``); forward pitch ``theta`` in
  the dip.  Spine1 takes 80 % of the roll back, so the chest stays upright;
* **pelvis height**: leg ``k`` with hip ``H_k = P + R_p o_k`` reaches its ankle ``A_k`` with knee flexion
  ``phi_s`` when ``P_y = A_ky + sqrt(d_s^2 - |H_k - A_k|_xz^2) - (R_p o_k)_y`` with ``d_s^2 = l1^2 + l2^2 +
  2 l1 l2 cos phi_s`` (law of cosines; ``l1``, ``l2`` thigh and shin); ``P_y`` is the soft minimum
  ``m - tau log sum_k exp(-(P_k - m) / tau)`` (``m`` the minimum, ``tau`` = 2 mm; never above ``m``, so
  both legs reach) over both legs, minus the dip ``depth * profile(t)``.  ``phi_s`` is the flexion of the
  straighter knee: 4.5-5.5 degrees plus a slow (12-20 s) wander of up to 1-2.5 degrees.  Near straight,
  flexion is sensitive to reach (d = 2 l cos(phi / 2) for equal bones: 1 mm less reach is ~2 degrees
  more at phi = 6), so standing knees measure 5-12 degrees;
* **legs (two-bone IK)**: ``d = |A - H|``, hip angle ``alpha = acos((l1^2 + d^2 - l2^2) / (2 l1 d))``, knee
  ``K = H + l1 (cos alpha u + sin alpha v)`` with ``u = (A - H) / d`` and ``v`` the forward direction
  (mean of pelvis and foot heading) made orthogonal to ``u``: the knee bends forward in the plane of the
  leg.  Hip world frame ``G_hip = [y_w x z_w, y_w, z_w]`` with ``y_w = (H - K) / l1`` and ``z_w = v``
  orthogonalised to ``y_w``; local hip ``R_p^T G_hip``; knee ``R_x(phi)`` about its local (lateral) axis,
  ``phi = pi - acos((l1^2 + l2^2 - d^2) / (2 l1 l2))``; ankle ``(G_hip R_x(phi))^T R_y(psi_f) R_x(-pitch)``,
  so a planted foot is flat and keeps its heading.  This needs the stand-in's straight, vertical rest legs
  (hip, knee and ankle on one vertical line), which :class:`LegGeometry` checks.

:func:`stance_motion` verifies by forward kinematics that every ankle lands where it was asked (1e-6 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.smplx import JOINT_NAMES, joint_fk

J = {name: JOINT_NAMES.index(name) for name in JOINT_NAMES[:22]}
SIDES = ("left", "right")
#: Joints whose local rotations the stance sets (pelvis = global orient, hips, knees, ankles).
STANCE_JOINTS = (J["pelvis"], J["left_hip"], J["right_hip"], J["left_knee"], J["right_knee"], J["left_ankle"],
                 J["right_ankle"])
_SOFTMIN_M = 0.002
_MAX_ROLL = 0.08  # rad, soft clip of the pelvis roll
_ROLL_SHARE = 0.75  # share of the two legs' height difference the roll takes up (the loaded knee stays straighter)
_SPINE_COUNTER_ROLL = 0.8  # share of the pelvis roll that spine1 takes back (the chest stays upright)


def _quintic(x: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (clipped outside): ``10 x^3 - 15 x^4 + 6 x^5``."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (6.0 * x - 15.0))


def _bump(x: np.ndarray) -> np.ndarray:
    """``64 x^3 (1 - x)^3`` on [0, 1], 0 outside: peak 1 at 1/2, flat (C2) at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return 64.0 * (x * (1.0 - x)) ** 3


def _matrices(axis: str, angle: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about a principal axis by ``angle`` (T,) rad."""
    vectors = np.zeros((np.size(angle), 3))
    vectors[:, "xyz".index(axis)] = angle
    return Rotation.from_rotvec(vectors).as_matrix()


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class LegGeometry:
    """The subject's rest legs (metres, model frame), from ``rest_joints(model, betas)`` and the floor.

    Attributes:
        pelvis: (3,) rest pelvis joint ``J_0`` (``p_0 = J_0 + trans``).
        hip_offsets: (2, 3) rest hip joints minus the pelvis joint, left then right.
        thigh, shin: (2,) hip-knee and knee-ankle lengths.
        ankle_height: (2,) ankle joint above the sole of a flat foot (rest ankle y minus the floor y).
        toe_offsets: (2, 3) rest toe-base joints minus the ankles.
    """

    pelvis: np.ndarray
    hip_offsets: np.ndarray
    thigh: np.ndarray
    shin: np.ndarray
    ankle_height: np.ndarray
    toe_offsets: np.ndarray

    @classmethod
    def from_rest(cls, rest: np.ndarray, floor_y: float) -> LegGeometry:
        hips, knees, ankles, toes = (rest[[J[f"left_{n}"], J[f"right_{n}"]]] for n in ("hip", "knee", "ankle",
                                                                                        "foot"))
        thigh, shin = knees - hips, ankles - knees
        if np.abs(thigh[:, [0, 2]]).max() > 1e-9 or np.abs(shin[:, [0, 2]]).max() > 1e-9:
            raise ValueError("LegGeometry: the analytic leg IK needs vertical rest legs (hip, knee and ankle on one "
                             "vertical line, as in the beat2g1 stand-in)")
        return cls(pelvis=rest[J["pelvis"]].copy(), hip_offsets=hips - rest[J["pelvis"]],
                   thigh=np.linalg.norm(thigh, axis=1), shin=np.linalg.norm(shin, axis=1),
                   ankle_height=ankles[:, 1] - floor_y, toe_offsets=toes - ankles)


@dataclass(frozen=True)
class Step:
    """One step: foot ``foot`` leaves the floor at ``lift`` s and is planted again at ``land`` s.

    Ground positions are the ankle's ``(x, z)`` in metres (Y-up world), headings rad about +y.
    """

    foot: str
    lift: float
    land: float
    height: float                 # m, peak lift of the ankle joint
    start: tuple[float, float]
    end: tuple[float, float]
    heading_start: float
    heading_end: float
    pitch: float                  # rad, peak toe-up pitch mid-swing
    hover: bool = False           # a shuffle: the foot skims the floor (lift under the 2 cm contact band)

    @property
    def length(self) -> float:
        """Horizontal distance (m) between the take-off and landing positions of the ankle."""
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))


@dataclass(frozen=True)
class Dip:
    """A crouch-like dip of the pelvis: down over ``down`` s, ``hold`` s at ``depth`` m, up over ``up`` s;
    deepest from ``time`` to ``time + hold``.  ``pitch`` rad of forward pelvis tilt at the bottom."""

    time: float
    depth: float
    down: float
    hold: float
    up: float
    pitch: float

    def window(self) -> tuple[float, float]:
        return self.time - self.down, self.time + self.hold + self.up


@dataclass(frozen=True)
class Lean:
    """A sustained forward lean from the ankles (the ``sustained_lean`` defect): the pelvis moves ``forward`` m
    ahead of where the weight shifts put it (along the body's forward axis), over ``rise`` s from ``start`` s
    (minimum-jerk), and stays there to the end of the take; the feet stay planted and the chest upright, so the
    centre of mass ends up ahead of the toes while every joint stays smooth and in range."""

    start: float
    rise: float
    forward: float

    def profile(self, t: np.ndarray) -> np.ndarray:
        """0 -> 1 share of the lean at times ``t`` (s)."""
        return _quintic((t - self.start) / self.rise)


@dataclass(frozen=True)
class RaisedFoot:
    """The ``one_leg_stance`` defect: foot ``foot``'s ankle rises ``height`` m over ``rise`` s from ``start`` s
    (minimum-jerk) and stays up to the end of the take, the pelvis still between both feet."""

    foot: str
    start: float
    rise: float
    height: float

    def profile(self, t: np.ndarray) -> np.ndarray:
        """0 -> 1 share of the raise at times ``t`` (s)."""
        return _quintic((t - self.start) / self.rise)


@dataclass(frozen=True)
class Shift:
    """A weight shift: the left foot's share of the weight moves to ``left_share`` from ``start`` s over
    ``duration`` s (minimum-jerk)."""

    start: float
    duration: float
    left_share: float


@dataclass(frozen=True)
class StancePlan:
    """Everything random about a take's lower body (see the module docstring)."""

    feet: tuple[tuple[float, float], tuple[float, float]]  # initial ankle ground positions, left, right (m)
    headings: tuple[float, float]                          # initial foot headings (rad about +y)
    steps: tuple[Step, ...]
    dip: Dip | None
    initial_share: float                                   # weight share on the left foot at t = 0
    shifts: tuple[Shift, ...]
    knee_flexion: float                                    # rad, standing flexion of the straighter knee
    knee_wander: tuple[float, float, float]                # (amplitude rad, period s, phase rad)
    sway: tuple[tuple[float, float, float], ...]           # (lateral m, forward m, frequency Hz) per component
    sway_phases: tuple[tuple[float, float], ...]
    lean: Lean | None = None                               # the ``sustained_lean`` defect only
    raised: RaisedFoot | None = None                       # the ``one_leg_stance`` defect only


def _body_axes(heading: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane (x, z) lateral (subject's left) and forward unit vectors for a heading about +y."""
    return np.array([np.cos(heading), -np.sin(heading)]), np.array([np.sin(heading), np.cos(heading)])


def _plan_steps(rng, count: int, duration: float, blocked: list[tuple[float, float]], feet, headings):
    """Step times (at least 4.5 s apart, 1.5 s clear of the ``blocked`` windows), on alternating feet, and
    geometry: 10-28 cm in any direction, so that the feet end 12-40 cm apart sideways (the left foot on the
    left), at most 22 cm apart front to back, their midpoint within 45 cm of the start; turned by up to 0.2 rad;
    swing 0.45-0.65 s.  Every second step is a hover (a shuffle, as real speakers do): 5-10 cm, the ankle lifted
    only 1.2-2 cm (inside the 2 cm contact band), toes up by at most 0.03 rad, swing 0.3-0.4 s."""
    lifts: list[float] = []
    for _ in range(400):
        if len(lifts) == count:
            break
        t = float(rng.uniform(2.5, duration - 3.5))
        if all(abs(t - s) > 4.5 for s in lifts) and all(not (a - 1.5 < t < b + 1.5) for a, b in blocked):
            lifts.append(t)
    feet = [np.array(feet[0]), np.array(feet[1])]
    headings = list(headings)
    steps = []
    foot = int(rng.integers(2))
    for index, lift in enumerate(sorted(lifts)):
        hover = index % 2 == 1
        other = 1 - foot
        body = 0.5 * (headings[0] + headings[1])
        lateral, forward = _body_axes(body)
        sign = 1.0 if foot == 0 else -1.0  # the left foot stays on the left (+lateral) of the right one
        for _ in range(200):
            length = float(rng.uniform(0.05, 0.10) if hover else rng.uniform(0.10, 0.28))
            angle = float(rng.uniform(-np.pi, np.pi))
            end = feet[foot] + length * (np.cos(angle) * lateral + np.sin(angle) * forward)
            width = sign * (end - feet[other]) @ lateral
            offset = (end - feet[other]) @ forward
            centre = 0.5 * (end + feet[other])
            if 0.12 <= width <= 0.40 and abs(offset) <= 0.22 and np.linalg.norm(centre) <= 0.45:
                break
        else:  # a short step back towards a comfortable stance
            end = feet[other] + sign * 0.2 * lateral
        turn = float(rng.uniform(-0.2, 0.2))
        land = lift + float(rng.uniform(0.30, 0.40) if hover else rng.uniform(0.45, 0.65))
        steps.append(Step(foot=SIDES[foot], lift=lift, land=land,
                          height=float(rng.uniform(0.012, 0.02) if hover else rng.uniform(0.04, 0.12)),
                          start=(float(feet[foot][0]), float(feet[foot][1])), end=(float(end[0]), float(end[1])),
                          heading_start=headings[foot], heading_end=headings[foot] + turn,
                          pitch=float(rng.uniform(0.0, 0.03) if hover else rng.uniform(0.08, 0.22)), hover=hover))
        feet[foot], headings[foot] = end, headings[foot] + turn
        foot = other
    return tuple(steps)


def plan_stance(rng: np.random.Generator, duration: float, facing: float, legs: LegGeometry,
                moving: bool = True, lean: bool = False, raised: bool = False) -> StancePlan:
    """Draw a take's stance: feet about hip width apart, turned out 3-8 degrees; with ``moving``, steps, one dip
    of 8-12 cm, idle weight shifts and postural sway; without, a still stance (the ``feet_sliding`` defect holds
    the legs still relative to the pelvis).  Moving takes step 2-3 times (2 under 40 s), so both feet step and
    every take has a hover (:func:`_plan_steps`).  With ``lean`` (the
    ``sustained_lean`` defect) a :class:`Lean` of 30-34 cm reached within the first 1.2-1.6 s and no steps: on
    one foot with the centre of pressure at the toe edge the ankle needs about its motor's full 50 N·m (0.99 of
    it, measured with this take's steps), and the lean must be the balance filter's alone.  With ``raised`` (the
    ``one_leg_stance`` defect) a :class:`RaisedFoot` of 15-20 cm reached within the first 0.8-1.0 s, no steps
    and no dip."""
    lateral, _ = _body_axes(facing)
    half = float(np.abs(legs.hip_offsets[:, 0]).mean()) + float(rng.uniform(0.0, 0.03))
    turnout = float(rng.uniform(0.05, 0.14))
    feet = tuple(tuple(float(c) for c in s * half * lateral) for s in (1.0, -1.0))
    headings = (facing + turnout, facing - turnout)
    flexion = float(np.radians(rng.uniform(4.5, 5.5)))
    wander = (float(np.radians(rng.uniform(1.0, 2.5))), float(rng.uniform(12.0, 20.0)),
              float(rng.uniform(0, 2 * np.pi)))
    if not moving:
        return StancePlan(feet=feet, headings=headings, steps=(), dip=None, initial_share=0.5, shifts=(),
                          knee_flexion=flexion, knee_wander=(0.0, 1.0, 0.0), sway=(), sway_phases=())
    dip_time = float(rng.uniform(0.25, 0.7) * duration)
    dip = Dip(time=dip_time, depth=float(rng.uniform(0.08, 0.12)), down=float(rng.uniform(0.5, 0.7)),
              hold=float(rng.uniform(0.1, 0.25)), up=float(rng.uniform(0.6, 0.8)), pitch=float(rng.uniform(0.05, 0.1)))
    count = 0 if lean or raised else min(int(rng.integers(2, 4)), 2 if duration < 40.0 else 3)
    steps = _plan_steps(rng, count, duration, [dip.window()], feet, headings)
    lifted = RaisedFoot(foot=SIDES[int(rng.integers(2))], start=0.1, rise=float(rng.uniform(0.7, 0.9)),
                        height=float(rng.uniform(0.15, 0.20))) if raised else None
    # Weight: onto the stance foot before each step, back over the new support after it.
    shifts = []
    for step in steps:
        stance_share = float(rng.uniform(0.72, 0.82))
        shifts.append(Shift(step.lift - 0.75, 0.7, 1.0 - stance_share if step.foot == "left" else stance_share))
        shifts.append(Shift(step.land + 0.05, 0.9, float(rng.uniform(0.4, 0.6))))
    busy = [(s.lift - 0.9, s.land + 1.1) for s in steps] + [(dip.window()[0] - 0.3, dip.window()[1] + 0.3)]
    clock = float(rng.uniform(1.0, 3.0))
    while clock < duration - 2.0:
        length = float(rng.uniform(1.2, 2.2))
        clash = [b for a, b in busy if a < clock + length and clock < b]
        if clash:
            clock = max(clash) + 0.1
            continue
        shifts.append(Shift(clock, length, float(rng.uniform(0.3, 0.7))))
        clock += length + float(rng.uniform(3.0, 7.0))
    sway = tuple((float(rng.uniform(0.003, 0.006)), float(rng.uniform(0.003, 0.006)), float(rng.uniform(0.08, 0.3)))
                 for _ in range(2))
    phases = tuple((float(rng.uniform(0, 2 * np.pi)), float(rng.uniform(0, 2 * np.pi))) for _ in range(2))
    initial_share = float(rng.uniform(0.4, 0.6))
    leaning = Lean(start=0.1, rise=float(rng.uniform(1.1, 1.5)), forward=float(rng.uniform(0.30, 0.34))) if lean \
        else None
    return StancePlan(feet=feet, headings=headings, steps=steps, dip=None if raised else dip,
                      initial_share=initial_share, shifts=tuple(sorted(shifts, key=lambda s: s.start)),
                      knee_flexion=flexion, knee_wander=wander, sway=sway, sway_phases=phases, lean=leaning,
                      raised=lifted)


@dataclass(frozen=True)
class LowerBody:
    """The stance of every frame.

    Attributes:
        rotvecs: (T, 7, 3) local axis-angle (rad) of :data:`STANCE_JOINTS`.
        spine_correction: (T, 3) rotation vector to pre-multiply spine1's local rotation with (takes back
            most of the pelvis roll, so the chest stays upright).
        trans: (T, 3) SMPL-X root translation (m, Y-up world, floor at y = 0).
        ankles: (T, 2, 3) asked-for ankle joint positions (m), left then right.
        flexion: (T, 2) knee flexion (rad) of the IK solution.
    """

    rotvecs: np.ndarray
    spine_correction: np.ndarray
    trans: np.ndarray
    ankles: np.ndarray
    flexion: np.ndarray


def _feet_tracks(plan: StancePlan, legs: LegGeometry, t: np.ndarray):
    """Ankle positions (T, 2, 3), foot headings (T, 2) and toe-up pitch (T, 2) from the plan."""
    ground = np.repeat(np.array(plan.feet, dtype=np.float64)[None], t.size, axis=0)  # (T, 2, 2)
    heading = np.repeat(np.array(plan.headings, dtype=np.float64)[None], t.size, axis=0)
    lift, pitch = np.zeros((t.size, 2)), np.zeros((t.size, 2))
    for step in plan.steps:
        k = SIDES.index(step.foot)
        s = (t - step.lift) / (step.land - step.lift)
        ground[:, k] += np.outer(_quintic(s), np.subtract(step.end, step.start))
        heading[:, k] += (step.heading_end - step.heading_start) * _quintic(s)
        lift[:, k] += step.height * _bump(s)
        pitch[:, k] += step.pitch * _bump(s)
    if plan.raised is not None:
        lift[:, SIDES.index(plan.raised.foot)] += plan.raised.height * plan.raised.profile(t)
    ankles = np.stack([ground[..., 0], legs.ankle_height + lift, ground[..., 1]], axis=-1)
    return ankles, heading, pitch


def _weight(plan: StancePlan, t: np.ndarray) -> np.ndarray:
    share, level = np.full(t.size, plan.initial_share), plan.initial_share
    for shift in plan.shifts:
        share += (shift.left_share - level) * _quintic((t - shift.start) / shift.duration)
        level = shift.left_share
    return share


def _dip_profile(dip: Dip | None, t: np.ndarray) -> np.ndarray:
    if dip is None:
        return np.zeros(t.size)
    return _quintic((t - dip.time + dip.down) / dip.down) * (1.0 - _quintic((t - dip.time - dip.hold) / dip.up))


def _pelvis_heights(P_xz, R, legs: LegGeometry, ankles, reach2):
    """Per-leg pelvis heights (T, 2) at which each leg reaches its ankle with squared distance ``reach2``."""
    hips = np.einsum("tij,kj->tki", R, legs.hip_offsets)  # (T, 2, 3)
    horizontal = np.stack([P_xz[:, None, 0] + hips[..., 0], P_xz[:, None, 1] + hips[..., 2]], -1) \
        - ankles[..., [0, 2]]
    vertical = np.sqrt(np.maximum(reach2 - (horizontal ** 2).sum(-1), 1e-6))
    return ankles[..., 1] + vertical - hips[..., 1]


def stance_motion(plan: StancePlan, legs: LegGeometry, frames: int, fps: float = 30.0) -> LowerBody:
    """Evaluate ``plan`` on ``frames`` frames (module docstring) and check the ankles by FK."""
    t = np.arange(frames) / fps
    ankles, heading, pitch = _feet_tracks(plan, legs, t)
    share = _weight(plan, t)
    psi = heading.mean(axis=1)
    lateral = np.stack([np.cos(psi), -np.sin(psi)], -1)
    forward = np.stack([np.sin(psi), np.cos(psi)], -1)
    P_xz = share[:, None] * ankles[:, 0, [0, 2]] + (1.0 - share[:, None]) * ankles[:, 1, [0, 2]]
    for (a_lat, a_fwd, frequency), (p_lat, p_fwd) in zip(plan.sway, plan.sway_phases, strict=True):
        P_xz += a_lat * np.sin(2 * np.pi * frequency * t + p_lat)[:, None] * lateral
        P_xz += a_fwd * np.sin(2 * np.pi * frequency * 1.3 * t + p_fwd)[:, None] * forward
    if plan.lean is not None:
        P_xz += plan.lean.forward * plan.lean.profile(t)[:, None] * forward
    amplitude, period, phase = plan.knee_wander
    flexion_s = plan.knee_flexion + amplitude * 0.5 * (1.0 + np.sin(2 * np.pi * t / period + phase))
    l1, l2 = legs.thigh[None], legs.shin[None]
    reach2 = l1 ** 2 + l2 ** 2 + 2 * l1 * l2 * np.cos(flexion_s)[:, None]  # (T, 2)
    dip = _dip_profile(plan.dip, t)
    theta = (plan.dip.pitch if plan.dip else 0.0) * dip
    yaw, pitch_p = _matrices("y", psi), _matrices("x", theta)
    # Roll: lift the hip whose leg allows a higher pelvis, by half the difference each side.
    heights = _pelvis_heights(P_xz, yaw @ pitch_p, legs, ankles, reach2)
    half_width = float(np.abs(legs.hip_offsets[:, 0]).mean())
    raw = np.arcsin(np.clip(_ROLL_SHARE * (heights[:, 0] - heights[:, 1]) / (2 * half_width), -1.0, 1.0))
    gamma = _MAX_ROLL * np.tanh(raw / _MAX_ROLL)
    R_p = yaw @ _matrices("z", gamma) @ pitch_p
    heights = _pelvis_heights(P_xz, R_p, legs, ankles, reach2)
    low = heights.min(axis=1, keepdims=True)
    P_y = low[:, 0] - _SOFTMIN_M * np.log(np.exp(-(heights - low) / _SOFTMIN_M).sum(axis=1))
    P_y = P_y - (plan.dip.depth if plan.dip else 0.0) * dip
    P = np.stack([P_xz[:, 0], P_y, P_xz[:, 1]], -1)

    # Two-bone IK, both legs at once: (T, 2, ...).
    H = P[:, None] + np.einsum("tij,kj->tki", R_p, legs.hip_offsets)
    reach = ankles - H
    d = np.linalg.norm(reach, axis=-1)
    d_max = (l1 + l2) * np.cos(np.radians(1.0))  # never quite straight (> 2 degrees of flexion)
    d = np.minimum(d, d_max)
    u = reach / np.linalg.norm(reach, axis=-1, keepdims=True)
    foot_forward = np.stack([np.sin(heading), np.zeros_like(heading), np.cos(heading)], -1)
    pelvis_forward = np.stack([forward[:, 0], np.zeros(frames), forward[:, 1]], -1)[:, None]
    f = _unit(foot_forward + pelvis_forward)
    v = _unit(f - (f * u).sum(-1, keepdims=True) * u)
    alpha = np.arccos(np.clip((l1 ** 2 + d ** 2 - l2 ** 2) / (2 * l1 * d), -1.0, 1.0))
    knee = H + l1[..., None] * (np.cos(alpha)[..., None] * u + np.sin(alpha)[..., None] * v)
    phi = np.pi - np.arccos(np.clip((l1 ** 2 + l2 ** 2 - d ** 2) / (2 * l1 * l2), -1.0, 1.0))
    y_w = _unit(H - knee)
    z_w = _unit(v - (v * y_w).sum(-1, keepdims=True) * y_w)
    G_hip = np.stack([np.cross(y_w, z_w), y_w, z_w], axis=-1)  # columns: the thigh's x, y, z axes in world
    R_knee = _matrices("x", phi.ravel()).reshape(frames, 2, 3, 3)
    G_knee = G_hip @ R_knee
    G_foot = (_matrices("y", heading.ravel()) @ _matrices("x", -pitch.ravel())).reshape(frames, 2, 3, 3)
    hip_local = np.swapaxes(R_p, -1, -2)[:, None] @ G_hip
    ankle_local = np.swapaxes(G_knee, -1, -2) @ G_foot

    def rotvec(matrices):
        return Rotation.from_matrix(matrices.reshape(-1, 3, 3)).as_rotvec().reshape(frames, -1, 3)

    rotvecs = np.concatenate([rotvec(R_p), rotvec(hip_local), rotvec(R_knee), rotvec(ankle_local)], axis=1)
    body = LowerBody(rotvecs=rotvecs, spine_correction=np.stack(
        [np.zeros(frames), np.zeros(frames), -_SPINE_COUNTER_ROLL * gamma], -1), trans=P - legs.pelvis,
        ankles=ankles, flexion=phi)
    _check_ankles(body, legs)
    return body


def _check_ankles(body: LowerBody, legs: LegGeometry) -> None:
    """FK of the stance alone (Y-up): every ankle must land where it was asked, to 1e-6 m."""
    frames = body.trans.shape[0]
    rest = np.zeros((55, 3))
    rest[J["pelvis"]] = legs.pelvis
    for k, side in enumerate(SIDES):
        rest[J[f"{side}_hip"]] = legs.pelvis + legs.hip_offsets[k]
        rest[J[f"{side}_knee"]] = rest[J[f"{side}_hip"]] - (0.0, legs.thigh[k], 0.0)
        rest[J[f"{side}_ankle"]] = rest[J[f"{side}_knee"]] - (0.0, legs.shin[k], 0.0)
    poses = np.zeros((frames, 55, 3))
    poses[:, list(STANCE_JOINTS)] = body.rotvecs
    fk = joint_fk(rest, poses, body.trans, z_up=False)
    error = np.abs(fk.positions[:, [J["left_ankle"], J["right_ankle"]]] - body.ankles).max()
    if not error < 1e-6:
        raise RuntimeError(f"stance_motion: the leg IK missed an ankle target by {error:.3g} m")


def sliding_offset(frames: int, fps: float = 30.0) -> np.ndarray:
    """(T, 3) m: the ``feet_sliding`` defect's glide of the whole body (25 cm, periods 3 s and 4 s)."""
    t = np.arange(frames) / fps
    return 0.25 * np.stack([np.sin(2 * np.pi * t / 3.0), np.zeros(frames), np.sin(2 * np.pi * t / 4.0)], 1)
