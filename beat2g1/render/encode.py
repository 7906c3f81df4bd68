"""Encoding frames and speech into an ``.mp4`` that browsers play: H.264 (yuv420p) and AAC, with the ffmpeg binary
that ``imageio-ffmpeg`` bundles (nothing from the system).

The speech is cut or padded with silence to exactly the video's length, ``frames / fps`` seconds, and resampled by
ffmpeg to :attr:`EncoderConfig.audio_rate` (48 kHz: an AAC frame of 1024 samples is then 21 ms, shorter than one video
frame, so the audio track ends within a frame of the video's end).  ``+faststart`` moves the index to the front, so a
browser starts playing before the whole file has arrived.  The file is written beside its target and renamed into
place when complete.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile as sf

from beat2g1.errors import Beat2g1Error


class RenderError(Beat2g1Error, ValueError):
    """A video cannot be rendered or encoded as asked (a bad size or rate, an encoder failure); names the fix."""


@dataclass(frozen=True, kw_only=True)
class EncoderConfig:
    """H.264/AAC settings.

    Attributes:
        crf: x264 constant rate factor (0-51; 23 is x264's default quality, lower is better and larger).
        preset: x264 speed preset (``veryfast``: about 3 x faster than ``medium`` for ~10 % more bytes).
        audio_rate: AAC sample rate, Hz.
        audio_kbps: AAC bit rate, kbit/s.
    """

    crf: int = 23
    preset: str = "veryfast"
    audio_rate: int = 48000
    audio_kbps: int = 96


def fit_audio(samples: np.ndarray, sample_rate: int, seconds: float) -> np.ndarray:
    """``samples`` cut or padded with zeros to ``round(seconds * sample_rate)`` samples (float32)."""
    wanted = int(round(seconds * sample_rate))
    samples = np.asarray(samples, dtype=np.float32).reshape(-1)[:wanted]
    return np.pad(samples, (0, wanted - len(samples)))


class VideoEncoder:
    """Frames in, an ``.mp4`` out: ``with VideoEncoder(path, ...) as video: video.write(rgb)`` (module docstring).

    Args:
        path: the ``.mp4`` to write.
        width, height: frame size in pixels (even: yuv420p halves both for colour).
        fps: frames per second.
        audio: mono float samples at ``sample_rate`` (None: no audio track), fitted to ``num_frames / fps``.
        num_frames: the frames that will be written (sets the audio length).
    """

    def __init__(self, path: str | os.PathLike[str], *, width: int, height: int, fps: float, num_frames: int,
                 audio: np.ndarray | None, sample_rate: int, config: EncoderConfig = EncoderConfig()) -> None:
        if width % 2 or height % 2 or width < 16 or height < 16:
            raise RenderError(f"--size: {width}x{height}: width and height must be even and at least 16 (H.264 with "
                              "yuv420p colour); e.g. --size 640x360")
        self.path, self.width, self.height = Path(path), int(width), int(height)
        self.fps, self.num_frames, self.config = float(fps), int(num_frames), config
        self.audio, self.sample_rate = audio, int(sample_rate)
        self.frames_written = 0
        self._folder: tempfile.TemporaryDirectory | None = None
        self._writer = None

    def __enter__(self) -> VideoEncoder:
        import imageio_ffmpeg

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._folder = tempfile.TemporaryDirectory(dir=self.path.parent, prefix=f".{self.path.name}.")
        folder = Path(self._folder.name)
        self._partial = folder / self.path.name
        audio_path = None
        if self.audio is not None:
            audio_path = folder / "speech.wav"
            sf.write(audio_path, fit_audio(self.audio, self.sample_rate, self.num_frames / self.fps),
                     self.sample_rate, subtype="PCM_16")
        c = self.config
        output = ["-crf", str(c.crf), "-preset", c.preset, "-movflags", "+faststart", "-map_metadata", "-1",
                  "-fflags", "+bitexact"]
        if audio_path is not None:
            output += ["-ar", str(c.audio_rate), "-b:a", f"{c.audio_kbps}k", "-ac", "1"]
        self._writer = imageio_ffmpeg.write_frames(
            str(self._partial), (self.width, self.height), fps=self.fps, codec="libx264", pix_fmt_out="yuv420p",
            quality=None, macro_block_size=2, output_params=output, ffmpeg_log_level="error",
            audio_path=None if audio_path is None else str(audio_path), audio_codec="aac")
        self._writer.send(None)
        return self

    def write(self, frame: np.ndarray) -> None:
        """Append one ``(height, width, 3)`` uint8 RGB frame."""
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame {self.frames_written}: expected ({self.height}, {self.width}, 3) uint8, got "
                             f"{frame.shape} {frame.dtype}")
        self._writer.send(np.ascontiguousarray(frame))
        self.frames_written += 1

    def __exit__(self, kind, error, trace) -> None:
        try:
            if self._writer is not None:
                self._writer.close()  # waits for ffmpeg; raises if it failed
            if kind is None:
                if self.frames_written != self.num_frames:
                    raise ValueError(f"{self.path}: {self.frames_written} frames written, {self.num_frames} "
                                     "announced")
                os.replace(self._partial, self.path)
        finally:
            if self._folder is not None:
                self._folder.cleanup()
