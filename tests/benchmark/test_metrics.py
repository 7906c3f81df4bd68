"""Metrics on inputs with known values."""

import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from benchmark.metrics import (
    beat_alignment,
    contact_sliding,
    diversity,
    fixed_base_positions,
    foot_ground_error,
    frechet_distance,
    gaussian,
    mean_jerk,
    multimodality,
    world_poses,
)


def still(robot, frames=40):
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    return RobotMotion.from_qpos(qpos)


def test_still_pose_has_no_diversity_and_no_jerk(robot):
    motion = still(robot)
    assert diversity(fixed_base_positions(motion, robot)) == pytest.approx(0.0, abs=1e-12)
    assert mean_jerk(world_poses(motion, robot).positions, 30.0) == pytest.approx(0.0, abs=1e-9)
    assert foot_ground_error(world_poses(motion, robot).sole_points) == pytest.approx(0.0, abs=1e-12)


def test_diversity_closed_form():
    # One coordinate alternating +a/-a around its mean: mean |x - mean| = a per frame.
    x = np.zeros((10, 2))
    x[:, 0] = 0.3 * np.where(np.arange(10) % 2, 1.0, -1.0)
    assert diversity(x) == pytest.approx(0.3)


def test_sine_jerk_closed_form():
    """p(t) = A sin(w t) sampled at h = 1/fps: the third difference is exactly
    A (2 sin(w h / 2))^3 cos(w (t + 3h/2)), so jerk = |A (2 fps sin(w / (2 fps)))^3 cos(w (t + 1.5 h))|,
    which tends to A w^3 |cos| as fps grows."""
    fps, amplitude, omega = 30.0, 0.1, 2 * np.pi * 1.0
    t = np.arange(3000) / fps
    positions = np.zeros((t.size, 1, 3))
    positions[:, 0, 0] = amplitude * np.sin(omega * t)
    expected = np.mean(np.abs(amplitude * (2 * fps * np.sin(omega / (2 * fps))) ** 3
                              * np.cos(omega * (t[:-3] + 1.5 / fps))))
    assert mean_jerk(positions, fps) == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(2 / np.pi * amplitude * omega**3, rel=0.01)


def test_multimodality():
    rng = np.random.default_rng(0)
    sample = rng.normal(size=(20, 30, 3))
    assert multimodality([sample] * 20) == 0.0
    shifted = [sample, sample + 0.01]  # every one of 90 coordinates 1 cm apart in every frame
    assert multimodality(shifted) == pytest.approx(0.9)
    assert multimodality([sample, sample[:10] + 0.01]) == pytest.approx(0.9)  # common prefix
    with pytest.raises(ValueError, match="at least 2 samples"):
        multimodality([sample])


def test_foot_ground_error_counts_floating_and_sinking():
    soles = np.zeros((4, 2, 3, 3))
    soles[:, 1, :, 2] = 1.0  # the right foot is lifted; the left is on the ground
    soles[2, 0, :, 2] = -0.02  # sinking 2 cm in one frame
    soles[3, 0, :, 2] = 0.04  # both feet above the ground by 4 cm in another
    assert foot_ground_error(soles) == pytest.approx((0 + 0 + 0.02 + 0.04) / 4)


def test_frechet_distance_of_gaussians_closed_form():
    # Diagonal Gaussians: |mu1 - mu2|^2 + sum (s1 + s2 - 2 sqrt(s1 s2)) = |dmu|^2 + sum (sqrt s1 - sqrt s2)^2.
    mu1, mu2 = np.array([0.0, 1.0]), np.array([3.0, -1.0])
    s1, s2 = np.diag([4.0, 1.0]), np.diag([1.0, 9.0])
    expected = 9 + 4 + (2 - 1) ** 2 + (1 - 3) ** 2
    assert frechet_distance(mu1, s1, mu2, s2, epsilon=0.0) == pytest.approx(expected)
    assert frechet_distance(mu1, s1, mu1, s1) == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(1)
    features = rng.normal(size=(5000, 4))
    mu, sigma = gaussian(features)
    shifted = gaussian(features + [1.0, 0, 0, 0])  # same covariance, means 1 apart
    assert frechet_distance(mu, sigma, *shifted, epsilon=0.0) == pytest.approx(1.0, rel=1e-6)
    assert frechet_distance(mu, sigma, *shifted) == pytest.approx(1.0, rel=1e-6)  # eps cancels for equal covariances
    with pytest.raises(ValueError, match="expected shape"):
        gaussian(features[:1])


def test_contact_sliding_of_a_planted_foot_moving_at_known_speed():
    fps, frames = 30.0, 60
    soles = np.zeros((frames, 2, 4, 3))
    soles[:, 1, :, 2] = 0.3  # right foot in the air: never in contact
    soles[:, 0, :, 0] = 0.15 * np.arange(frames)[:, None] / fps  # left foot on the ground, sliding at 0.15 m/s
    assert contact_sliding(soles, fps) == pytest.approx(0.15)
    soles[30:, 0, :, 2] = 0.3  # lifted half-way: still one interval, same speed
    assert contact_sliding(soles, fps) == pytest.approx(0.15)
    soles[:, 0, :, 2] = 0.3
    assert np.isnan(contact_sliding(soles, fps))  # no contact at all


def test_alignment_score_closed_form():
    from benchmark.metrics.beat_alignment import alignment_score

    onsets = np.array([1.0, 2.0, 3.0])
    assert alignment_score(onsets, [onsets.copy()], 0.3) == pytest.approx(1.0)
    shifted = alignment_score(onsets, [onsets + 0.3], 0.3)
    assert shifted == pytest.approx(np.exp(-0.5))  # every onset one sigma from its beat
    assert alignment_score(onsets, [onsets, np.array([])], 0.3) == pytest.approx(0.5)  # a body without beats
    assert np.isnan(alignment_score(np.array([]), [onsets], 0.3))


def test_motion_beats_on_audio_onsets_score_near_the_maximum():
    """Clicks in the audio at known times; an arm that pauses (speed minimum) exactly at each click."""
    from benchmark.metrics.beat_alignment import audio_onsets, beat_alignment

    rate, fps, seconds = 16000, 30.0, 12.0
    clicks = np.arange(2.5, 9.6, 0.8)
    audio = np.zeros(int(seconds * rate), np.float32)
    rng = np.random.default_rng(0)
    for c in clicks:
        start = int(c * rate)
        audio[start:start + 800] = rng.normal(0, 0.5, 800) * np.hanning(800)
    onsets = audio_onsets(audio, rate)
    assert np.abs(onsets[:, None] - clicks[None, :]).min(axis=0).max() < 0.05  # librosa finds every click
    t = np.arange(int(seconds * fps)) / fps
    phase = 2 * np.pi * (t - clicks[0]) / 0.8
    # Speed 0.2 * (1.5 - cos(phase)) (its exact integral below): minima exactly at the clicks, which fall
    # on frames, and above the 0.1 threshold after normalising.
    x = 0.2 * (1.5 * t - 0.8 / (2 * np.pi) * np.sin(phase))
    positions = np.zeros((t.size, 1, 3))
    positions[:, 0, 0] = x
    mean_speed = np.array([0.3])
    aligned = beat_alignment(onsets, positions, fps, mean_speed)
    assert aligned > 0.97
    off = beat_alignment(onsets + 0.4, positions, fps, mean_speed)  # half a period late
    assert off < 0.6 * aligned  # onsets ~0.37 s (1.2 sigma) from the nearest beat: exp(-0.76) ~ 0.47


def _speech_like(seconds: float, rate: int, seed: int) -> np.ndarray:
    """Noise bursts of random length, loudness and spacing (a stand-in for syllables)."""
    rng = np.random.default_rng(seed)
    audio, t = np.zeros(int(seconds * rate), np.float32), 0.1
    while t < seconds - 0.3:
        length = int(rng.uniform(0.05, 0.25) * rate)
        start = int(t * rate)
        audio[start:start + length] = rng.normal(0, rng.uniform(0.05, 0.6), length) * np.hanning(length)
        t += rng.uniform(0.15, 0.6)
    return audio


def _emage_ba(audio, rate, positions, fps, mean_speed, sigma=0.3, order=7, threshold=0.1, trim_s=2.0):
    """EMAGE's BC re-derived from its description (shared/notes/metrics.md §2.1), without the 60-frame offset
    quirk: onsets detected on the audio cut to [2 s, (T - 60) / 30 s); forward / central / backward velocity
    differences; speed over the per-body mean speed; minima within +-order frames of the trimmed window above
    the threshold; per body the mean over onsets of exp(-d^2 / (2 sigma^2)) to the nearest beat (0 without
    beats); the mean over bodies.  Times are relative to the window start."""
    import librosa
    from scipy.signal import argrelextrema

    frames, mask = len(positions), int(trim_s * fps)
    cut = audio[int(trim_s * rate):int((frames - mask) / fps * rate)]
    onsets = librosa.onset.onset_detect(y=cut, sr=rate, hop_length=512, units="time")
    velocity = np.empty_like(positions)
    velocity[0] = (positions[1] - positions[0]) * fps
    velocity[-1] = (positions[-1] - positions[-2]) * fps
    velocity[1:-1] = (positions[2:] - positions[:-2]) * fps / 2
    window = (np.linalg.norm(velocity, axis=-1) / mean_speed)[mask:frames - mask]
    per_body = []
    for j in range(window.shape[1]):
        minima = argrelextrema(window[:, j], np.less, order=order)[0]
        beats = minima[window[minima, j] > threshold] / fps
        if beats.size == 0:
            per_body.append(0.0)
            continue
        per_body.append(np.mean([np.exp(-np.min((beats - b) ** 2) / (2 * sigma**2)) for b in onsets]))
    return float(np.mean(per_body)), onsets


def test_beat_alignment_equals_an_independent_rederivation_of_emage():
    """The same positions and audio to the project's BA (onsets on the trimmed audio) and to the
    re-derivation above: the same onsets (shifted by the 2 s cut) and the same score."""
    from benchmark.metrics import clip_onsets

    rate, fps = 16000, 30.0
    for seed, frames in ((0, 360), (1, 450), (2, 135)):
        audio = _speech_like(frames / fps, rate, seed)
        rng = np.random.default_rng(seed)
        t = np.arange(frames)[:, None] / fps
        positions = np.stack([0.05 * np.sin(2 * np.pi * rng.uniform(0.5, 2.5, 7) * t + rng.uniform(0, 6, 7))
                              + 0.01 * rng.normal(size=(frames, 7)) for _ in range(3)], axis=-1)
        mean_speed = rng.uniform(0.2, 0.5, 7)
        expected, emage_onsets = _emage_ba(audio, rate, positions, fps, mean_speed)
        onsets = clip_onsets(audio, rate, frames, fps)
        np.testing.assert_allclose(onsets - 2.0, emage_onsets, rtol=0, atol=1e-12)
        assert beat_alignment(onsets, positions, fps, mean_speed) == pytest.approx(expected, rel=1e-12, abs=1e-15)
        if frames == 360:
            assert 0.2 < expected < 1.0 and len(onsets) > 5  # a non-trivial case


def test_onsets_change_when_detected_on_the_whole_clip():
    """Why v2 detects on the trimmed audio: librosa normalises the onset envelope to the audio it is given, so
    detecting on the whole clip and dropping the onsets outside the window gives another onset set."""
    from benchmark.metrics import audio_onsets, clip_onsets

    rate, fps, frames = 16000, 30.0, 900
    audio = _speech_like(frames / fps, rate, 3)
    audio[: 2 * rate] *= 8.0  # a loud first 2 s (cut off by the trim) rescales the whole-clip envelope
    trimmed = clip_onsets(audio, rate, frames, fps)
    whole = audio_onsets(audio, rate)
    whole = whole[(whole >= 2.0) & (whole < (frames - 60) / fps)]
    assert len(trimmed) != len(whole) or not np.allclose(trimmed, whole, atol=1e-9)


def test_per_clip_trim_gives_the_minimum_length_it_implies():
    from benchmark.metrics import BeatAlignmentConfig, clip_onsets

    config = BeatAlignmentConfig()
    assert config.trim_frames(30.0) == 60 and config.min_frames(30.0) == 135 and config.version == 2
    rng = np.random.default_rng(0)
    audio = _speech_like(6.0, 16000, 4)
    assert clip_onsets(audio, 16000, 134, 30.0).size == 0
    positions = rng.normal(size=(134, 2, 3))
    assert np.isnan(beat_alignment(np.array([2.5]), positions, 30.0, np.ones(2)))
