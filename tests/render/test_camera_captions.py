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


def test_a_long_label_stays_inside_its_panel_on_a_dark_band():
    """A method name and clip id far wider than a 640x360 video's panel: wrapped (the clip id whole on its own
    line, readable), on a dark band, and no pixel of the left panel's label reaches the right panel or its margin."""
    from beat2g1.render.captions import LABEL_MARGIN, LABEL_MIN_SCALE, draw_label, fit_label

    label = "SGDiT (beat2g1 reference), demo-size: 712 steps, 3.0 min CPU, recipe demo\n4_dario_0_1_1-000010"
    sky = np.full((360, 320, 3), 230, np.uint8)  # the light sky behind a label
    left, right = draw_label(sky.copy(), label), draw_label(sky.copy(), "reference")
    frame = np.concatenate([left, right], axis=1)
    changed = np.argwhere((frame != np.concatenate([sky, sky], axis=1)).any(axis=2))
    in_left = changed[changed[:, 1] < 320]
    assert in_left[:, 1].max() < 320 - LABEL_MARGIN and changed[changed[:, 1] >= 320][:, 1].min() >= 320 + LABEL_MARGIN
    lines, scale = fit_label(label, 320, 360)
    assert lines[-1] == "4_dario_0_1_1-000010" and scale >= LABEL_MIN_SCALE and len(lines) <= 3
    band = left[in_left[:, 0].min():in_left[:, 0].max() + 1, in_left[:, 1].min():in_left[:, 1].max() + 1]
    assert np.median(band) < 120 and band.max() > 200  # white text on a dark band, not light on the light sky
