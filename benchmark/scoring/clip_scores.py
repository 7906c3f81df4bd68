"""Per-clip statistics of one prediction against its reference, over their common temporal prefix.

Every dataset-level metric is a weighted mean of these (frames for Div and foot error, valid frame-body
pairs for jerk, trimmed frames for BA, contact intervals for C-Slide), so the per-clip table holds each
value with its weight and the aggregate and its bootstrap intervals are sums over the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import ContactDetector, sliding_peaks
from beat2g1.robot import G1
from benchmark.metrics import (
    BeatAlignmentConfig,
    beat_alignment,
    diversity,
    fixed_base_positions,
    foot_ground_error,
    mean_jerk,
    multimodality,
    world_poses,
)
from benchmark.metrics.beat_alignment import body_speeds


def prefix(motion: RobotMotion, frames: int) -> RobotMotion:
    """The first ``frames`` frames of ``motion``."""
    if frames == motion.num_frames:
        return motion
    return RobotMotion(motion.root_pos[:frames], motion.root_quat_wxyz[:frames], motion.q[:frames], motion.fps)


def mean_body_speeds(motions: list[RobotMotion], bodies: np.ndarray, robot: G1) -> np.ndarray:
    """``(J,)`` mean speed (m/s) of fixed-base ``bodies`` over every frame of ``motions`` (BA's normaliser)."""
    total, frames = np.zeros(len(bodies)), 0
    for motion in motions:
        speeds = body_speeds(fixed_base_positions(motion, robot)[:, bodies], motion.fps)
        total += speeds.sum(axis=0)
        frames += len(speeds)
    if frames == 0:
        raise ValueError("mean_body_speeds: no frames (the reference split is empty)")
    return total / frames


@dataclass(frozen=True)
class ClipScores:
    """Per-clip values (NaN where undefined) and weights, prediction and reference on ``frames`` frames.

    Units: div m, jerk m/s^3, foot_error m, contact_sliding m/s, ba dimensionless in [0, 1].
    """

    frames: int
    div: float
    ref_div: float
    ba: float
    ref_ba: float
    ba_frames: int
    jerk: float
    ref_jerk: float
    jerk_pairs: int
    foot_error: float
    contact_sliding: float
    contact_intervals: int


def clip_scores(prediction: RobotMotion, reference: RobotMotion, onsets: np.ndarray, mean_speed: np.ndarray,
                upper_body: np.ndarray, robot: G1, beat: BeatAlignmentConfig = BeatAlignmentConfig(),
                contact: ContactDetector = ContactDetector(),
                fixed: tuple[np.ndarray, np.ndarray] | None = None) -> ClipScores:
    """Every per-clip metric except MM, on the common prefix of ``prediction`` and ``reference``.

    Args:
        onsets: speech onset times (s) of the clip's audio.
        mean_speed: ``(J,)`` BA speed normaliser of the ``upper_body`` body indices (m/s).
        fixed: the fixed-base body positions ``(T, 30, 3)`` (m) of the prediction's and the reference's common
            prefix, when the caller already has them (computed when None).
    """
    frames = min(prediction.num_frames, reference.num_frames)
    pred, ref = prefix(prediction, frames), prefix(reference, frames)
    fixed_pred, fixed_ref = fixed or (fixed_base_positions(pred, robot), fixed_base_positions(ref, robot))
    world_pred, world_ref = world_poses(pred, robot), world_poses(ref, robot)
    trim = int(round(beat.trim_s * pred.fps))
    peaks = sliding_peaks(world_pred.sole_points, pred.fps, contact)
    return ClipScores(
        frames=frames,
        div=diversity(fixed_pred), ref_div=diversity(fixed_ref),
        ba=beat_alignment(onsets, fixed_pred[:, upper_body], pred.fps, mean_speed, beat),
        ref_ba=beat_alignment(onsets, fixed_ref[:, upper_body], ref.fps, mean_speed, beat),
        ba_frames=max(frames - 2 * trim, 0),
        jerk=mean_jerk(world_pred.positions, pred.fps), ref_jerk=mean_jerk(world_ref.positions, ref.fps),
        jerk_pairs=max(frames - 3, 0) * world_pred.positions.shape[1],
        foot_error=foot_ground_error(world_pred.sole_points),
        contact_sliding=float(peaks.mean()) if peaks.size else float("nan"),
        contact_intervals=int(peaks.size),
    )


def clip_multimodality(samples: list[RobotMotion], robot: G1) -> float:
    """MM of one input (m): mean pairwise L1 distance of the samples' fixed-base body positions."""
    return multimodality([fixed_base_positions(sample, robot) for sample in samples])
