"""Constructed G1 motions with known properties, for the filter tests and ``perf/quality_filters.py``.

They are synthetic inputs, not data: :func:`gesture_motion` is the standing pose plus smooth random
joint motion of co-speech amplitude (mostly arms, 1-2 Hz content, gestures in front of the body),
and :data:`HAND_IN_TORSO` a left-arm pose that puts the left (rubber) hand about 4.5 cm deep into the
torso's convex hull while no other link pair touches.  :func:`synthetic_statistics_table` makes a
statistics table of invented clips (random rule statistics, speakers, splits, lengths) for ablation
tests and timings.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from beat2g1.motion import FPS, RobotMotion, canonicalize
from beat2g1.robot import G1, load_g1
from filters.config import FilterConfig, load_config
from filters.registry import all_rules
from filters.statistics import StatisticsTable

#: Left-arm joint angles (rad) that push the left hand into the torso (found by IK on the hand
#: position, then checked to touch no other pair): hull penetration 0.0446 m, pair torso_link /
#: left_wrist_yaw_link (the rubber hand is a mesh of left_wrist_yaw_link).
HAND_IN_TORSO: dict[str, float] = {
    "left_shoulder_pitch_joint": -1.252, "left_shoulder_roll_joint": 0.196, "left_shoulder_yaw_joint": -1.859,
    "left_elbow_joint": 0.121, "left_wrist_roll_joint": -0.728, "left_wrist_pitch_joint": -0.973,
    "left_wrist_yaw_joint": -1.48,
}

# Gesture amplitude (rad, 1 sigma) and offset from the standing pose (rad) per joint-name fragment;
# the offset lifts the arms into gesture space (forward, slightly out).  Right-arm roll/yaw mirror.
_GESTURE = {
    "shoulder_pitch": (0.25, -0.5), "shoulder_roll": (0.08, 0.2), "shoulder_yaw": (0.25, 0.0),
    "elbow": (0.30, -0.1), "wrist_roll": (0.35, 0.0), "wrist_pitch": (0.25, 0.0), "wrist_yaw": (0.20, 0.0),
    "waist_yaw": (0.08, 0.0), "waist_roll": (0.02, 0.0), "waist_pitch": (0.03, 0.0),
    "hip_pitch": (0.0, 0.0), "hip_roll": (0.0, 0.0), "hip_yaw": (0.0, 0.0), "knee": (0.0, 0.0),
    "ankle_pitch": (0.0, 0.0), "ankle_roll": (0.0, 0.0),
}
_MIRRORED = ("shoulder_roll", "shoulder_yaw", "wrist_roll", "wrist_yaw")


def standing_motion(frames: int, robot: G1 | None = None, fps: float = FPS) -> RobotMotion:
    """``frames`` copies of the standing pose (soles on z = 0)."""
    robot = robot or load_g1()
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    return RobotMotion.from_qpos(qpos, fps)


def with_joints(motion: RobotMotion, values: dict[str, float | np.ndarray], frames: slice | None = None,
                robot: G1 | None = None) -> RobotMotion:
    """A copy of ``motion`` with some joints set (scalars or ``(T,)`` arrays) on ``frames`` (default all)."""
    robot = robot or load_g1()
    q = motion.q.copy()
    rows = slice(None) if frames is None else frames
    for name, value in values.items():
        q[rows, robot.joint_index(name)] = value
    return RobotMotion(motion.root_pos, motion.root_quat_wxyz, q, motion.fps)


def gesture_motion(frames: int, seed: int = 0, robot: G1 | None = None, fps: float = FPS,
                   smoothing_s: float = 0.15, style: dict[str, tuple[float, float]] | None = None) -> RobotMotion:
    """Standing pose plus smooth random joint motion of gesture-like amplitude, grounded.

    Each joint follows white noise low-passed by a Gaussian of ``smoothing_s`` seconds (sigma), scaled
    to the joint's gesture amplitude (arms 0.08-0.35 rad, waist <= 0.08 rad) around the standing pose
    plus a gesture-space offset, clipped to the joint limits.  Legs and base keep the standing pose
    (feet planted, no sliding); the clip is canonicalised (lowest sole point at z = 0).  ``style``
    replaces ``(amplitude, offset)`` of joint-name fragments, e.g. ``{"shoulder_roll": (0.12, 0.0)}``
    keeps the arms close to the body.
    """
    table = _GESTURE | (style or {})
    robot = robot or load_g1()
    rng = np.random.default_rng(seed)
    amplitude, offset = np.zeros(robot.joint_lower.size), np.zeros(robot.joint_lower.size)
    for j, name in enumerate(robot.joint_names):
        part = next(key for key in table if key in name)
        sign = -1.0 if name.startswith("right_") and part in _MIRRORED else 1.0
        amplitude[j], offset[j] = table[part][0], sign * table[part][1]
    noise = gaussian_filter1d(rng.normal(size=(frames, amplitude.size)), smoothing_s * fps, axis=0, mode="reflect")
    noise /= noise.std(axis=0, keepdims=True)
    q = np.clip(robot.standing_joint_positions + offset + amplitude * noise, robot.joint_lower, robot.joint_upper)
    root = np.tile(robot.standing_root_position, (frames, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1))
    motion, _ = canonicalize(root, quat, q, fps, robot)
    return motion


def synthetic_statistics_table(clips: int, seed: int = 0, config: FilterConfig | None = None,
                               speakers: int = 25, held_out: int = 3) -> StatisticsTable:
    """A statistics table of ``clips`` invented clips: for ablation tests and timings, not data.

    Every rule statistic is drawn log-normally around its default threshold (median at 0.3x, so that
    each rule drops a few percent of the clips; ``inf`` thresholds around 1), speakers ``"1".."N"`` with
    the last ``held_out`` in split ``"val"``, the others ``"train"``, and lengths of 2-15 s.
    """
    config = config or load_config()
    rng = np.random.default_rng(seed)
    speaker = rng.integers(1, speakers + 1, clips)
    seconds = rng.uniform(2.0, 15.0, clips)
    columns: dict[str, np.ndarray] = {
        "clip_id": np.array([f"clip_{i:06d}" for i in range(clips)], dtype=object),
        "speaker": np.array([str(s) for s in speaker.tolist()], dtype=object),
        "split": np.where(speaker > speakers - held_out, "val", "train").astype(object),
        "motion_seconds": seconds,
        "audio_seconds": seconds + rng.uniform(0.0, 1.5, clips) / FPS,
    }
    thresholds = config.thresholds()
    for rule in all_rules():
        scale = thresholds[rule.name] if np.isfinite(thresholds[rule.name]) else 1.0
        columns[rule.column] = 0.3 * scale * rng.lognormal(0.0, 0.6, clips)
    for key, value in config.statistic_parameters().items():
        columns[key] = np.full(clips, value, dtype=object if isinstance(value, str) else None)
    return StatisticsTable(columns, config, asset_sha256=load_g1().asset.sha256)
