"""Preview videos for result pages: a prediction beside its reference, with the clip's speech.

Each preview is an ``.mp4`` (:func:`beat2g1.render.render_video`: the G1's meshes when OpenGL works, else the stick
figure) of the first :attr:`PreviewConfig.seconds` of the clip, prediction left and reference right, the spoken word
as a caption, and a poster frame (``.jpg``).  Every entry scored in one process shows the same preview clips
(:func:`pick_preview_clips`), so each reference panel is rendered once and reused (:func:`_reference_images`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.render import Panel, RenderConfig, RenderedVideo, render_video
from beat2g1.render.video import render_frames
from beat2g1.robot import G1


@dataclass(frozen=True)
class PreviewConfig:
    """Preview layout (version 2: videos with speech): duration (s), frame rate, the whole frame's size in pixels
    (two panels side by side)."""

    version: int = 2
    seconds: float = 4.0
    fps: float = 10.0
    width: int = 480
    height: int = 270

    def render_config(self) -> RenderConfig:
        return RenderConfig(width=self.width, height=self.height, fps=self.fps)


def pick_preview_clips(clip_ids: list[str], count: int) -> list[str]:
    """``count`` clip ids evenly spaced over the sorted list (deterministic)."""
    if count <= 0 or not clip_ids:
        return []
    ids = sorted(clip_ids)
    picks = np.unique(np.linspace(0, len(ids) - 1, min(count, len(ids))).round().astype(int))
    return [ids[i] for i in picks]


_REFERENCE_CACHE: dict[tuple, np.ndarray] = {}
#: Reference panels kept (a score run previews a few clips; each is ~10 MB at the default size).
_REFERENCE_CACHE_SIZE = 8


def _reference_images(reference: RobotMotion, robot: G1, config: PreviewConfig) -> np.ndarray:
    """The reference panel's frames, rendered once per motion and configuration in this process."""
    qpos = reference.qpos
    key = (hashlib.sha256(np.ascontiguousarray(qpos).tobytes()).hexdigest(), reference.fps, config,
           str(robot.asset.mjcf_path))
    if key not in _REFERENCE_CACHE:
        if len(_REFERENCE_CACHE) >= _REFERENCE_CACHE_SIZE:
            _REFERENCE_CACHE.pop(next(iter(_REFERENCE_CACHE)))
        _REFERENCE_CACHE[key] = render_frames(qpos, reference.fps, robot=robot, config=config.render_config(),
                                              panels=2, max_seconds=config.seconds)
    return _REFERENCE_CACHE[key]


def render_preview(prediction: RobotMotion, reference: RobotMotion, path: str | os.PathLike[str], robot: G1,
                   config: PreviewConfig = PreviewConfig(), *, audio: np.ndarray | None = None,
                   sample_rate: int = 16000, words: Sequence[tuple[str, float, float]] = ()) -> RenderedVideo:
    """Write the preview ``.mp4`` (and its ``.jpg`` poster) of ``prediction`` beside ``reference`` to ``path``,
    with ``audio`` (the clip's speech) and ``words`` as captions."""
    path = Path(path)
    panels = [Panel(label="prediction", qpos=prediction.qpos, fps=prediction.fps),
              Panel(label="reference", qpos=reference.qpos, fps=reference.fps,
                    images=_reference_images(reference, robot, config))]
    return render_video(path, panels, robot=robot, audio=audio, sample_rate=sample_rate, words=words,
                        config=config.render_config(), max_seconds=config.seconds, poster=True, progress=False)
