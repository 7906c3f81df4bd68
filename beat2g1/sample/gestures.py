"""SMPL-X pose sequences for the sample corpus: an idle stance with speech-timed gestures.

All rotations are local to the parent joint in the SMPL-X rest (T-pose) frame: Y up, facing +z,
subject's left = +x.  A take is built from:

* idle stance: arms hanging slightly forward and out, elbows bent 15 degrees, or (``hands_by_thighs``, as real
  speakers rest between gestures) hanging straight down beside the thighs, elbows bent 6 degrees; breathing (spine
  pitch, 0.25 Hz), slow upper-body twist (spine1 yaw) and head wander;
* beat gestures on stressed words: the upper arm swings from its rest direction towards a
  stroke direction while the elbow flexes, peaking just after the stressed syllable's onset
  (preparation 0.35 s, hold 0.1 s, retraction 0.5 s); overlapping strokes blend continuously;
* head nods (10 degrees of head pitch) on some stressed words, jaw opening on voiced syllables;
* only in the ``fast_wrists`` defect: a hand flap at the end of every stroke (:func:`_flaps`: the wrist about
  its rest frame's z axis, which the retargeter maps onto the G1's wrist yaw, at :data:`FLAP_HZ`), smooth and
  in range but faster than the robot's wrist motors.

The pelvis, legs and root translation (feet, steps, weight shifts, the dip) come from
:mod:`beat2g1.sample.stance`; :class:`MotionStyle` carries the per-speaker choices and the deliberate
defects of some takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.sample.script import Script
from beat2g1.smplx import JOINT_NAMES

FPS = 30
J = {name: JOINT_NAMES.index(name) for name in JOINT_NAMES[:25]}
DEFECTS = ("arms_through_torso", "beyond_reach", "jitter", "feet_sliding", "length_mismatch", "sustained_lean",
           "fast_wrists", "one_leg_stance")
#: The ``fast_wrists`` defect: on every stroke the hand flaps (wrist about z) at this frequency (Hz) and amplitude
#: (rad) for :data:`FLAP_CYCLES` cycles, peak speed ``2 pi f A`` = 28.6 rad/s, past the G1 wrist pitch/yaw motors'
#: 22 rad/s but below 6 Hz (the high-frequency filter's band) and at most 0.94 rad per frame.
FLAP_HZ, FLAP_RAD, FLAP_CYCLES = 3.5, 1.3, 1.5


@dataclass(frozen=True)
class MotionStyle:
    """How one speaker moves in one take (angles in rad, lengths in m)."""

    gesture_rate: float = 0.6      # probability that a stressed content word gets a stroke
    amplitude: float = 1.0         # scales stroke directions' departure from rest and elbow flexion
    right_handed: float = 0.7      # probability that a stroke uses the right arm
    facing: float = 0.0            # initial heading of the body about +y (the stance's feet set it later)
    hands_by_thighs: bool = False  # rest the hands beside the thighs between gestures (else slightly forward, out)
    defect: str | None = None      # one of DEFECTS, or None for a clean take


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _pulse(t: np.ndarray, peak: float, rise: float = 0.35, hold: float = 0.1, fall: float = 0.5) -> np.ndarray:
    """0 -> 1 -> 0 envelope: up over ``rise`` s before ``peak``, ``hold`` s at 1, down over ``fall`` s."""
    return _smoothstep((t - peak + rise) / rise) * (1.0 - _smoothstep((t - peak - hold) / fall))


def _swing(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Shortest rotations (T, 3) rotvec taking unit ``rest`` (3,) onto unit ``target`` (T, 3)."""
    axis = np.cross(rest, target)
    sin = np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.arctan2(sin, target @ rest[:, None])
    return np.where(sin > 1e-12, axis / np.where(sin > 1e-12, sin, 1.0) * angle, 0.0)


def _about(axis: str, angle: np.ndarray) -> np.ndarray:
    """(T, 3) rotation vectors about a principal axis."""
    vectors = np.zeros((np.size(angle), 3))
    vectors[:, "xyz".index(axis)] = angle
    return vectors


def _arm(t, strokes, side: str, style: MotionStyle, rng: np.random.Generator):
    """Shoulder and elbow rotation vectors (T, 3) of one arm from its strokes [(peak time, weight)]."""
    sign = 1.0 if side == "left" else -1.0
    rest = np.array([sign * 0.06, -0.995, 0.02] if style.hands_by_thighs else [sign * 0.22, -0.97, 0.10])
    rest /= np.linalg.norm(rest)
    direction = np.tile(rest, (t.size, 1))
    total = np.zeros(t.size)
    elbow = np.zeros(t.size)
    blended = np.zeros((t.size, 3))
    for peak in strokes:
        weight = _pulse(t, peak)
        if style.defect == "arms_through_torso":  # upper arm across the front, forearm folded into the chest
            target, flexion = np.array([-sign * 0.7, 0.15, 0.7]), 2.4
        elif style.defect == "beyond_reach":      # arm thrown straight up, fully extended
            target, flexion = np.array([sign * 0.25, 0.96, 0.10]), 0.0
        else:
            target = np.array([sign * rng.uniform(0.15, 0.6), rng.uniform(-0.55, -0.05), rng.uniform(0.55, 0.95)])
            target = rest + style.amplitude * (target / np.linalg.norm(target) - rest)
            flexion = style.amplitude * rng.uniform(0.7, 1.4)
        blended += weight[:, None] * target / np.linalg.norm(target)
        elbow += weight * flexion
        total += weight
    share = np.maximum(total, 1.0)
    direction = rest * np.maximum(0.0, 1.0 - total)[:, None] + blended / share[:, None]
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rest_flexion = 0.1 if style.hands_by_thighs else 0.26
    flexion = rest_flexion * np.maximum(0.0, 1.0 - total) + elbow / share
    # Elbow flexion brings the forearm forward (+z): about -y for the left arm, +y for the right.
    return _swing(np.array([sign, 0.0, 0.0]), direction), _about("y", -sign * flexion), total


def _flaps(t: np.ndarray, peaks: list[float]) -> np.ndarray:
    """Wrist angle about z (T,) rad of the ``fast_wrists`` defect: from each stroke peak ``p``, over ``FLAP_CYCLES``
    cycles, ``FLAP_RAD sin(2 pi FLAP_HZ tau) e(tau)`` with ``tau = t - p`` and an envelope ``e`` that ramps
    (smoothstep) over the first and the last quarter cycle: angle and speed start and end at 0, and the
    middle zero crossings reach the full speed ``2 pi FLAP_HZ FLAP_RAD``."""
    angle = np.zeros(t.size)
    span, ramp = FLAP_CYCLES / FLAP_HZ, 0.25 / FLAP_HZ
    for peak in peaks:
        tau = t - peak
        envelope = _smoothstep(tau / ramp) * _smoothstep((span - tau) / ramp)
        angle += FLAP_RAD * np.sin(2 * np.pi * FLAP_HZ * tau) * envelope
    return angle


def gesture_motion(script: Script, frames: int, style: MotionStyle, rng: np.random.Generator):
    """Return ``poses (T, 165)`` axis-angle of the upper body (pelvis and legs zero) and ``voiced (T,)``,
    the 0-1 voicing envelope (it drives the jaw and the jaw-drop expression)."""
    t = np.arange(frames) / FPS
    rotvec = np.zeros((frames, 55, 3))
    stressed = [w.syllables[w.stressed_syllable][0] for w in script.words if w.stressed_syllable >= 0]
    strokes = {"left": [], "right": []}
    nods = []
    last = -np.inf
    for onset in stressed:
        if onset - last > 0.6 and rng.random() < style.gesture_rate:
            strokes["right" if rng.random() < style.right_handed else "left"].append(onset + 0.05)
            last = onset
        elif rng.random() < 0.25:
            nods.append(onset)
    activity = np.zeros(frames)
    for side in ("left", "right"):
        shoulder, elbow, weight = _arm(t, strokes[side], side, style, rng)
        rotvec[:, J[f"{side}_shoulder"]] = shoulder
        rotvec[:, J[f"{side}_elbow"]] = elbow
        rotvec[:, J[f"{side}_wrist"]] = _about("x", -0.2 * weight)
        if style.defect == "fast_wrists":
            rotvec[:, J[f"{side}_wrist"]] += _about("z", _flaps(t, strokes[side]))
        rotvec[:, J[f"{side}_collar"]] = _about("z", (0.08 if side == "left" else -0.08) * weight)
        activity = np.maximum(activity, weight)
    if style.defect == "jitter":  # 9-13 Hz tremor of 3-5 degrees on both arms
        for name in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow"):
            frequency, amplitude = rng.uniform(9.0, 13.0, 3), np.radians(rng.uniform(3.0, 5.0, 3))
            rotvec[:, J[name]] += amplitude * np.sin(2 * np.pi * np.outer(t, frequency) + rng.uniform(0, 6, 3))
    breathing = np.radians(1.0) * np.sin(2 * np.pi * 0.25 * t)
    twist = np.radians(5.0) * np.sin(2 * np.pi * 0.04 * t + rng.uniform(0, 6))
    rotvec[:, J["spine1"]] = _about("x", 0.5 * breathing) + _about("y", twist)
    rotvec[:, J["spine2"]] = _about("x", breathing + np.radians(3.0) * activity)
    nod = sum((_pulse(t, onset, 0.15, 0.05, 0.3) for onset in nods), np.zeros(frames))
    rotvec[:, J["neck"]] = _about("y", np.radians(4.0) * np.sin(2 * np.pi * 0.07 * t))
    rotvec[:, J["head"]] = _about("x", np.radians(10.0) * nod)
    voiced = np.zeros(frames)
    for word in script.words:
        for start, end in word.syllables:
            voiced = np.maximum(voiced, _pulse(t, (start + end) / 2, 0.06, (end - start) * 0.4, 0.08))
    rotvec[:, J["jaw"]] = _about("x", np.radians(6.0) * voiced)
    return rotvec.reshape(frames, 165), voiced
