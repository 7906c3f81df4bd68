"""Beat alignment (BA): speech onsets matched to the nearest upper-body motion beat (EMAGE's BC).

Constants follow EMAGE's current evaluation code (metrics.md §2.1) unless stated:

1. audio onsets: ``librosa.onset.onset_detect(y, sr, hop_length=512, units="time")``;
2. per upper-body body ``j``: speed ``|v_tj|`` of fixed-base positions (``np.gradient``: one-sided at
   the ends, central inside), divided by the body's mean speed over the reference data;
3. motion beats: local speed minima within +-7 frames (``argrelextrema(order=7)``) whose normalised
   speed exceeds 0.1 (a pause inside motion, not stillness);
4. score of body ``j``: mean over onsets ``b`` of ``exp(-min_a (a - b)^2 / (2 sigma^2))``, sigma = 0.3 s,
   0 if the body has no beat; BA is the mean over the bodies;
5. the first and last 2 s are ignored (motion frames and onsets); EMAGE's 60-frame offset between its
   mask and its minima is a bug and is not reproduced.

Upper body of the G1: the torso, and per arm the shoulder (roll link), elbow and wrist (yaw link).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import argrelextrema

UPPER_BODY: tuple[str, ...] = ("torso_link", "left_shoulder_roll_link", "right_shoulder_roll_link",
                               "left_elbow_link", "right_elbow_link", "left_wrist_yaw_link", "right_wrist_yaw_link")


@dataclass(frozen=True)
class BeatAlignmentConfig:
    """BA parameters (version 1), recorded with every score."""

    version: int = 1
    sigma_s: float = 0.3
    minima_order: int = 7
    speed_threshold: float = 0.1
    trim_s: float = 2.0
    hop_length: int = 512
    bodies: tuple[str, ...] = UPPER_BODY


def audio_onsets(samples: np.ndarray, sample_rate: int, config: BeatAlignmentConfig = BeatAlignmentConfig()):
    """Onset times (s) of speech audio."""
    import librosa

    return librosa.onset.onset_detect(y=np.asarray(samples, dtype=np.float32), sr=sample_rate,
                                      hop_length=config.hop_length, units="time")


def body_speeds(positions: np.ndarray, fps: float) -> np.ndarray:
    """``(T, J)`` speeds (m/s) of ``positions (T, J, 3)``."""
    velocity = np.gradient(np.asarray(positions, dtype=np.float64), 1.0 / fps, axis=0)
    return np.linalg.norm(velocity, axis=-1)


def motion_beats(normalised_speed: np.ndarray, config: BeatAlignmentConfig = BeatAlignmentConfig()) -> list:
    """Per body, the frame indices of its motion beats (speed minima above the threshold)."""
    beats = []
    for j in range(normalised_speed.shape[1]):
        minima = argrelextrema(normalised_speed[:, j], np.less, order=config.minima_order)[0]
        beats.append(minima[normalised_speed[minima, j] > config.speed_threshold])
    return beats


def alignment_score(onsets: np.ndarray, beats: list, sigma: float) -> float:
    """Mean over bodies of the mean over onsets of ``exp(-d^2 / (2 sigma^2))``, ``d`` the distance (s)
    from the onset to the body's nearest beat; a body without beats scores 0; no onsets: NaN."""
    onsets = np.asarray(onsets, dtype=np.float64)
    if onsets.size == 0:
        return float("nan")
    scores = []
    for body in beats:
        body = np.asarray(body, dtype=np.float64)
        if body.size == 0:
            scores.append(0.0)
            continue
        nearest = np.min(np.abs(onsets[:, None] - body[None, :]), axis=1)
        scores.append(float(np.mean(np.exp(-(nearest**2) / (2.0 * sigma**2)))))
    return float(np.mean(scores))


def beat_alignment(onsets: np.ndarray, positions: np.ndarray, fps: float, mean_speed: np.ndarray,
                   config: BeatAlignmentConfig = BeatAlignmentConfig()) -> float:
    """BA of one clip from its audio ``onsets`` (s) and upper-body fixed-base ``positions (T, J, 3)``.

    ``mean_speed (J,)`` normalises each body's speed (the reference data's mean speed per body, m/s).
    Motion frames and onsets within ``trim_s`` of either end are ignored; NaN if nothing is left.
    """
    frames = positions.shape[0]
    trim = int(round(config.trim_s * fps))
    if frames <= 2 * trim + 2 * config.minima_order:
        return float("nan")
    speed = body_speeds(positions, fps) / np.maximum(np.asarray(mean_speed, dtype=np.float64), 1e-9)
    window = speed[trim:frames - trim]
    beats = [(b + trim) / fps for b in motion_beats(window, config)]
    onsets = np.asarray(onsets, dtype=np.float64)
    onsets = onsets[(onsets >= config.trim_s) & (onsets < (frames - trim) / fps)]
    return alignment_score(onsets, beats, config.sigma_s)
