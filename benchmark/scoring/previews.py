"""Preview animations for result pages: a prediction beside its reference, drawn from FK with OpenCV.

Each preview is an animated WebP (``cv2.imwriteanimation``): front and side stick-figure views of the
prediction (left) and the reference (right), over the first :attr:`PreviewConfig.seconds` of the clip.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.preview import PreviewStyle, draw_pose
from beat2g1.robot import G1, fk


@dataclass(frozen=True)
class PreviewConfig:
    """Preview layout (version 1): duration (s), frame rate of the animation, panel style, WebP quality."""

    version: int = 1
    seconds: float = 4.0
    fps: float = 10.0
    quality: int = 80
    style: PreviewStyle = field(default_factory=lambda: PreviewStyle(panel_width=150, panel_height=240))


def pick_preview_clips(clip_ids: list[str], count: int) -> list[str]:
    """``count`` clip ids evenly spaced over the sorted list (deterministic)."""
    if count <= 0 or not clip_ids:
        return []
    ids = sorted(clip_ids)
    picks = np.unique(np.linspace(0, len(ids) - 1, min(count, len(ids))).round().astype(int))
    return [ids[i] for i in picks]


def render_preview(prediction: RobotMotion, reference: RobotMotion, path: str | os.PathLike[str], robot: G1,
                   config: PreviewConfig = PreviewConfig()) -> Path:
    """Write the animated WebP of ``prediction`` beside ``reference`` to ``path``.

    Raises:
        OSError: OpenCV could not write the file.
    """
    frames = min(prediction.num_frames, reference.num_frames, int(config.seconds * prediction.fps))
    picks = np.arange(0, frames, max(1, int(round(prediction.fps / config.fps))))
    poses = [fk(m.root_pos[picks], m.root_quat_wxyz[picks], m.q[picks], robot) for m in (prediction, reference)]
    animation = cv2.Animation()
    images, durations = [], []
    for k, t in enumerate(picks):
        left = draw_pose(robot, poses[0], k, f"prediction {t / prediction.fps:.1f} s", config.style)
        right = draw_pose(robot, poses[1], k, "reference", config.style)
        images.append(np.concatenate([left, np.full((left.shape[0], 6, 3), 200, np.uint8), right], axis=1))
        durations.append(int(round(1000.0 / config.fps)))
    animation.frames, animation.durations, animation.loop_count = images, durations, 0
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwriteanimation(str(path), animation, [cv2.IMWRITE_WEBP_QUALITY, config.quality]):
        raise OSError(f"{path}: OpenCV could not write the preview animation (is WebP supported by this cv2 build?)")
    return path
