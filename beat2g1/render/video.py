"""One clip as a video: its motion(s) rendered side by side, the word being spoken as a caption, the speech muxed in.

A video shows one or more *panels* (a motion each: one for a clip, two for ``--compare``: prediction left,
reference right), each ``width / panels`` x ``height`` pixels with its own follow camera
(:mod:`beat2g1.render.camera`), all at the video's rate ``fps``: a motion at another rate is resampled
(:func:`beat2g1.export.resample_qpos`: linear joints and position, slerp for the base), so the panels stay in sync
frame for frame.  A motion of ``T`` frames at ``f`` lasts ``T / f`` s and becomes ``round(T * fps / f)`` video frames
(:func:`video_motion`); the video has as many frames as the longest panel (a shorter one holds its last pose), and
the speech is fitted to exactly that length (:mod:`beat2g1.render.encode`), so duration = frames / fps.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from beat2g1.export.resample import resample_qpos
from beat2g1.progress import Progress
from beat2g1.render.camera import CameraConfig, look_at_points
from beat2g1.render.captions import draw_caption, draw_label, words_at_frames
from beat2g1.render.encode import EncoderConfig, RenderError, VideoEncoder
from beat2g1.render.gl import GLChoice
from beat2g1.render.renderer import open_renderer
from beat2g1.render.scene import SceneConfig
from beat2g1.robot import G1

#: Version of what a rendered video shows and how (recorded with every video).
RENDER_VERSION = 2  # 2: labels fitted inside their panel on a dark band
_EXPLAINED: set[str] = set()


@dataclass(frozen=True, kw_only=True)
class RenderConfig:
    """What a video looks like.

    Attributes:
        width, height: the whole frame in pixels (even); panels split the width.
        fps: video frames per second.
        captions: draw the word being spoken.
        scene, camera, encoder: see :mod:`beat2g1.render.scene`, :mod:`~beat2g1.render.camera`,
            :mod:`~beat2g1.render.encode`.
    """

    width: int = 640
    height: int = 360
    fps: float = 30.0
    captions: bool = True
    scene: SceneConfig = field(default_factory=SceneConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    version: int = RENDER_VERSION

    def __post_init__(self) -> None:
        if not np.isfinite(float(self.fps)) or float(self.fps) <= 0.0:
            raise RenderError(f"--fps: expected a positive frame rate, got {self.fps}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, kw_only=True, eq=False)
class Panel:
    """One motion of a video: ``qpos (T, 36)`` at ``fps`` frames/s, and its label (top left, fitted inside the panel
    on a dark band, ``\n`` between its parts: :func:`beat2g1.render.captions.draw_label`).

    ``images`` are the panel's frames already rendered at the video's size and rate (:func:`render_frames`), for a
    motion shown in several videos (the reference beside each entry's prediction); ``qpos`` then only sets the
    panel's length."""

    label: str
    qpos: np.ndarray
    fps: float
    images: np.ndarray | None = None


@dataclass(frozen=True, kw_only=True)
class RenderedVideo:
    """What :func:`render_video` wrote.

    Attributes:
        path: the ``.mp4``; ``poster``: its first frame as a JPEG, or None.
        frames, fps: video frames and their rate; ``duration_s = frames / fps``.
        audio_s: seconds of speech muxed in (equal to ``duration_s``; 0 without audio).
        renderer: what drew the frames; ``fallback``: why it is the stick figure (None when it is not).
        seconds: wall time of rendering and encoding.
    """

    path: Path
    poster: Path | None
    frames: int
    fps: float
    duration_s: float
    audio_s: float
    renderer: str
    fallback: str | None
    seconds: float

    def to_dict(self) -> dict:
        record = asdict(self)
        record["path"] = self.path.name
        record["poster"] = None if self.poster is None else self.poster.name
        return record


def panel_width(config: RenderConfig, panels: int) -> int:
    """Pixels per panel: the frame's width split evenly, rounded down to even (H.264's colour planes)."""
    width = (config.width // panels) // 2 * 2
    if width < 16:
        raise RenderError(f"--size: {config.width} px is too narrow for {panels} panels of at least 16 px")
    return width


def render_video(path: str | os.PathLike[str], panels: Sequence[Panel], *, robot: G1,
                 audio: np.ndarray | None = None, sample_rate: int = 16000,
                 words: Sequence[tuple[str, float, float]] = (), config: RenderConfig = RenderConfig(),
                 max_seconds: float | None = None, poster: bool = False, gl: GLChoice | None = None,
                 progress: bool = True, description: str = "render") -> RenderedVideo:
    """Render ``panels`` with ``audio`` (mono, ``sample_rate`` Hz) and ``words`` (``(text, start s, end s)`` from
    the onset) into the ``.mp4`` at ``path`` (module docstring); only the first ``max_seconds`` when given (the
    first ``floor(max_seconds * fps)`` frames, at least one); with ``poster``, also ``<path>.jpg`` (frame 0).

    Raises:
        RenderError: no panels, an odd or too small size, a bad rate.
    """
    if not panels:
        raise RenderError("nothing to render: no motion given")
    start = time.perf_counter()
    path = Path(path)
    fps = float(config.fps)
    motions = [video_motion(p.qpos, p.fps, fps, max_seconds) for p in panels]
    frames = max(len(m) for m in motions)
    width = panel_width(config, len(panels))
    looks = [look_at_points(m[:, :3], fps, config.camera) for m in motions]
    captions = words_at_frames(words, frames, fps) if config.captions else [""] * frames
    opened = open_renderer(robot, width, config.height, config.scene, config.camera, gl)
    if opened.fallback is not None and opened.fallback not in _EXPLAINED:
        _EXPLAINED.add(opened.fallback)  # once per process, not once per video
        print(f"render: {opened.fallback}; drawing the stick figure instead of the G1's meshes")
    renderer = opened.renderer
    if audio is not None and max_seconds is not None:
        audio = np.asarray(audio)[:int(round(frames / fps * sample_rate))]
    with VideoEncoder(path, width=width * len(panels), height=config.height, fps=fps, num_frames=frames,
                      audio=audio, sample_rate=sample_rate, config=config.encoder) as video, \
            Progress(description, total=frames, unit="frames", enabled=progress) as bar:
        first = None
        for k in range(frames):
            tiles = []
            for panel, motion, look in zip(panels, motions, looks, strict=True):
                t = min(k, len(motion) - 1)
                tile = renderer.frame(motion[t], look[t]) if panel.images is None else panel.images[t].copy()
                tiles.append(draw_label(tile, panel.label))
            image = draw_caption(np.concatenate(tiles, axis=1) if len(tiles) > 1 else tiles[0], captions[k])
            video.write(image)
            if k == 0:
                first = image
            bar.advance()
    poster_path = None
    if poster and first is not None:
        poster_path = write_poster(path.with_suffix(".jpg"), first)
    return RenderedVideo(path=path, poster=poster_path, frames=frames, fps=fps, duration_s=frames / fps,
                         audio_s=0.0 if audio is None else frames / fps, renderer=renderer.name,
                         fallback=opened.fallback, seconds=time.perf_counter() - start)


def video_motion(qpos: np.ndarray, fps: float, video_fps: float, max_seconds: float | None = None) -> np.ndarray:
    """``qpos (T, 36)`` at ``fps`` as the video's frames at ``video_fps``: resampled, then its last pose held so that
    the video lasts as long as the motion, ``round(T * video_fps / fps)`` frames (a motion of ``T`` frames lasts
    ``T / fps`` s; resampling alone ends at the last frame's time, ``(T - 1) / fps``); cut to the first
    ``floor(max_seconds * video_fps)`` frames (at least one) when ``max_seconds`` is given."""
    motion = resample_qpos(qpos, fps, video_fps)
    frames = max(len(motion), int(round(len(qpos) * float(video_fps) / float(fps))))
    if max_seconds is not None:
        frames = max(1, min(frames, int(np.floor(max_seconds * float(video_fps) + 1e-9))))
    held = np.minimum(np.arange(frames), len(motion) - 1)
    return motion[held]


def render_frames(qpos: np.ndarray, fps: float, *, robot: G1, config: RenderConfig, panels: int,
                  max_seconds: float | None = None, gl: GLChoice | None = None) -> np.ndarray:
    """``(N, H, W, 3)`` uint8 frames of one panel of a ``panels``-panel video (unlabelled, uncaptioned): the motion
    resampled to ``config.fps`` and cut to ``max_seconds``, as :func:`render_video` would draw it."""
    fps_out = float(config.fps)
    motion = video_motion(qpos, fps, fps_out, max_seconds)
    look = look_at_points(motion[:, :3], fps_out, config.camera)
    renderer = open_renderer(robot, panel_width(config, panels), config.height, config.scene, config.camera,
                             gl).renderer
    return np.stack([renderer.frame(q, p) for q, p in zip(motion, look, strict=True)])


def write_poster(path: Path, image: np.ndarray) -> Path:
    """``image`` (RGB) as a JPEG at ``path``."""
    import cv2

    if not cv2.imwrite(str(path), np.ascontiguousarray(image[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, 85]):
        raise OSError(f"{path}: OpenCV could not write the poster frame")
    return path
