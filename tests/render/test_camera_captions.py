"""The follow camera (a zero-phase Gaussian of the pelvis path) and the caption of each frame, against direct
per-frame computations."""

from __future__ import annotations

import numpy as np

from beat2g1.render import CameraConfig, look_at_points, words_at_frames


def test_look_at_is_the_gaussian_smoothed_pelvis_at_a_fixed_height():
    fps, config = 30.0, CameraConfig(follow_sigma_s=0.5, look_height_m=0.7)
    rng = np.random.default_rng(0)
    frames = 300
    walk = np.column_stack([np.linspace(0.0, 1.0, frames), np.zeros(frames), np.full(frames, 0.78)])
    root = walk + rng.normal(0.0, 0.01, (frames, 3))  # 1 cm of jitter on a 1 m walk
    look = look_at_points(root, fps, config)
    sigma = 0.5 * fps
    offsets = np.arange(-int(4 * sigma), int(4 * sigma) + 1)
    kernel = np.exp(-0.5 * (offsets / sigma) ** 2)
    kernel /= kernel.sum()
    inner = slice(len(offsets), frames - len(offsets))
    direct = np.array([[np.dot(kernel, root[t + offsets, axis]) for axis in (0, 1)] for t in range(frames)[inner]])
    np.testing.assert_allclose(look[inner, :2], direct, atol=1e-9)
    assert np.all(look[:, 2] == 0.7)
    step = np.linalg.norm(np.diff(look[:, :2], axis=0), axis=1)
    assert step.std() < 0.1 * np.linalg.norm(np.diff(root[:, :2], axis=0), axis=1).std()  # the jitter is gone
    assert abs(look[frames // 2, 0] - 0.5) < 0.01  # ... and the walk is followed


def test_words_at_frames_matches_a_per_frame_search():
    words = [("so", 0.0, 0.2), ("then", 0.5, 0.9), ("we", 0.9, 1.0), ("go", 1.31, 1.6)]
    fps, frames = 30.0, 60
    expected = []
    for k in range(frames):
        t = k / fps
        expected.append(next((w for w, start, end in words if start <= t < end), ""))
    assert words_at_frames(list(reversed(words)), frames, fps) == expected
    assert words_at_frames([], 3, fps) == ["", "", ""]
