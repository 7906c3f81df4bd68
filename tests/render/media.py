"""What an encoded file holds, read back with the bundled ffmpeg (an independent decoder of our output)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np


def streams(path: Path) -> tuple[list[str], float]:
    """The stream lines ffmpeg prints for ``path`` and its container duration (s)."""
    import imageio_ffmpeg

    run = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)], capture_output=True,
                         text=True, check=False)
    lines = [line.strip() for line in run.stderr.splitlines() if line.strip().startswith("Stream #")]
    hours, minutes, seconds = re.search(r"Duration: (\d+):(\d+):([\d.]+)", run.stderr).groups()
    return lines, int(hours) * 3600 + int(minutes) * 60 + float(seconds)


def decoded_frames(path: Path) -> np.ndarray:
    """Every video frame of ``path`` as ``(N, H, W, 3)`` uint8 RGB."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    width, height = meta["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader])
