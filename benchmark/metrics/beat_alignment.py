"""Beat alignment (BA): speech onsets matched to the nearest upper-body motion beat (EMAGE's BC).

Constants follow EMAGE's current evaluation code (metrics.md §2.1) unless stated:

1. audio onsets: ``librosa.onset.onset_detect(y, sr, hop_length=512, units="time")``;
2. per upper-body body ``j``: speed ``|v_tj|`` of fixed-base positions (``np.gradient``: one-sided at
   the ends, central inside), divided by the body's mean speed over the reference data;
3. motion beats: local speed minima within +-7 frames (``argrelextrema(order=7)``) whose normalised
   speed exceeds 0.1 (a pause inside motion, not stillness);
4. score of body ``j``: mean over onsets ``b`` of ``exp(-min_a (a - b)^2 / (2 sigma^2))``, sigma = 0.3 s,
   0 if the body has no beat; BA is the mean over the bodies;
5. the first and last 2 s of each scored clip are cut off before anything is detected (trim policy
   :data:`TRIM_POLICY`): onsets are detected on the audio cut to ``[trim_s, T / fps - trim_s)`` (librosa
   rescales the onset envelope to the audio it is given, so detecting on the whole clip and dropping onsets
   afterwards gives another onset set), motion beats on the frames ``[trim, T - trim)``, ``trim = round(trim_s
   fps)``; a clip needs :meth:`BeatAlignmentConfig.min_frames` frames (135 at 30 fps) to have a minimum
   inside its window, shorter clips have no BA.  EMAGE's 60-frame offset between its mask and its minima
   is a bug and is not reproduced.

Version 2 (benchmark v2): onsets on the trimmed audio (version 1 detected them on the whole clip's audio).

Upper body of the G1: the torso, and per arm the shoulder (roll link), elbow and wrist (yaw link).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import argrelextrema

UPPER_BODY: tuple[str, ...] = ("torso_link", "left_shoulder_roll_link", "right_shoulder_roll_link",
                               "left_elbow_link", "right_elbow_link", "left_wrist_yaw_link", "right_wrist_yaw_link")


#: How the trim is applied, recorded with every BA score: each scored clip (segment) is cut on its own.
TRIM_POLICY = "per clip"


@dataclass(frozen=True)
class BeatAlignmentConfig:
    """BA parameters (version 2), recorded with every score."""

    version: int = 2
    sigma_s: float = 0.3
    minima_order: int = 7
    speed_threshold: float = 0.1
    trim_s: float = 2.0
    hop_length: int = 512
    bodies: tuple[str, ...] = UPPER_BODY

    def trim_frames(self, fps: float) -> int:
        """Frames cut at each end of a clip: ``round(trim_s x fps)`` (60 at 30 fps)."""
        return int(round(self.trim_s * fps))

    def min_frames(self, fps: float) -> int:
        """The shortest clip with a BA under the per-clip trim: ``2 trim + 2 order + 1`` frames (135 at 30 fps),
        so that the trimmed window holds one frame with ``order`` neighbours on each side."""
        return 2 * self.trim_frames(fps) + 2 * self.minima_order + 1


def audio_onsets(samples: np.ndarray, sample_rate: int, config: BeatAlignmentConfig = BeatAlignmentConfig()):
    """Onset times (s) of speech audio, from its first sample."""
    import librosa

    return librosa.onset.onset_detect(y=np.asarray(samples, dtype=np.float32), sr=sample_rate,
                                      hop_length=config.hop_length, units="time")


def clip_onsets(samples: np.ndarray, sample_rate: int, frames: int, fps: float,
                config: BeatAlignmentConfig = BeatAlignmentConfig()) -> np.ndarray:
    """Onset times (s, clip time) of a clip of ``frames`` motion frames, detected on its audio cut to
    ``[trim_s, frames / fps - trim_s)`` (sample ``round(t x sample_rate)`` for each bound), as EMAGE does;
    empty when the clip is shorter than :meth:`BeatAlignmentConfig.min_frames`."""
    if frames < config.min_frames(fps):
        return np.zeros(0)
    trim = config.trim_frames(fps)
    start, stop = round(trim / fps * sample_rate), round((frames - trim) / fps * sample_rate)
    cut = np.asarray(samples)[start:stop]
    if cut.size == 0:
        return np.zeros(0)
    return np.asarray(audio_onsets(cut, sample_rate, config), dtype=np.float64) + start / sample_rate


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
    """BA of one clip from its audio ``onsets`` (s, from :func:`clip_onsets` for the same ``T``) and upper-body
    fixed-base ``positions (T, J, 3)``.

    ``mean_speed (J,)`` normalises each body's speed (the reference data's mean speed per body, m/s).
    Motion frames and onsets within ``trim_s`` of either end are ignored; NaN when the clip is shorter than
    :meth:`BeatAlignmentConfig.min_frames` or has no onset in its window.
    """
    frames = positions.shape[0]
    trim = config.trim_frames(fps)
    if frames < config.min_frames(fps):
        return float("nan")
    speed = body_speeds(positions, fps) / np.maximum(np.asarray(mean_speed, dtype=np.float64), 1e-9)
    window = speed[trim:frames - trim]
    beats = [(b + trim) / fps for b in motion_beats(window, config)]
    onsets = np.asarray(onsets, dtype=np.float64)
    onsets = onsets[(onsets >= config.trim_s) & (onsets < (frames - trim) / fps)]
    return alignment_score(onsets, beats, config.sigma_s)
