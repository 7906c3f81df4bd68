"""Metrics on inputs with known values."""

import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from benchmark.metrics import (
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
