"""Encoding: H.264 yuv420p + AAC in an mp4 of exactly frames / fps seconds, the frames decodable as written."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.render import RenderError, VideoEncoder, fit_audio

from .media import decoded_frames, streams


def test_fit_audio_cuts_and_pads_to_the_video_length():
    samples = np.ones(1000, np.float32)
    assert len(fit_audio(samples, 16000, 0.05)) == 800
    padded = fit_audio(samples, 16000, 0.1)
    assert len(padded) == 1600 and padded[999] == 1.0 and not padded[1000:].any()


def test_encoded_file_plays_as_h264_with_aac_speech_of_the_video_length(tmp_path):
    fps, frames, width, height = 30.0, 20, 64, 48
    colours = np.linspace(30, 220, frames).astype(np.uint8)
    speech = 0.2 * np.sin(2 * np.pi * 200 * np.arange(16000) / 16000)  # 1 s, longer than the video: cut
    path = tmp_path / "clip.mp4"
    with VideoEncoder(path, width=width, height=height, fps=fps, num_frames=frames, audio=speech,
                      sample_rate=16000) as video:
        for c in colours:
            video.write(np.full((height, width, 3), (c, 255 - c, 128), np.uint8))
    lines, duration = streams(path)
    assert any("Video: h264" in s and "yuv420p" in s and f"{width}x{height}" in s and "30 fps" in s for s in lines)
    assert any("Audio: aac" in s and "48000 Hz" in s for s in lines)
    assert abs(duration - frames / fps) <= 1.0 / fps
    back = decoded_frames(path)
    assert len(back) == frames
    np.testing.assert_allclose(back[:, :, :, 0].mean(axis=(1, 2)), colours, atol=4)  # lossy, but the same frames
    assert list(tmp_path.iterdir()) == [path]  # the staging folder is gone


def test_odd_size_is_refused_with_the_fix(tmp_path):
    with pytest.raises(RenderError, match="--size: 65x48: .*even"):
        VideoEncoder(tmp_path / "x.mp4", width=65, height=48, fps=30, num_frames=1, audio=None, sample_rate=16000)
