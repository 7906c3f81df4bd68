"""Rendering clips (:class:`~beat2g1.export.ExportClip`: motions with their speech, from any export source) into a
folder: one ``<name>.mp4`` and ``<name>.jpg`` per motion, and ``render_report.json`` listing them."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from beat2g1.export.export import ExportClip
from beat2g1.hashing import file_sha256
from beat2g1.render.encode import RenderError
from beat2g1.render.video import Panel, RenderConfig, render_video
from beat2g1.robot import G1

REPORT_NAME = "render_report.json"


def render_clips(clips: Iterable[ExportClip], out: str | Path, *, robot: G1, config: RenderConfig = RenderConfig(),
                 reference: Callable[[str], ExportClip] | None = None, what: str = "motion",
                 max_seconds: float | None = None, source: Mapping | None = None, progress: bool = True,
                 say: Callable[[str], None] = print) -> list[dict]:
    """Render every motion of ``clips`` into ``out`` (module docstring); with ``reference``, each beside
    ``reference(clip_id)``'s first motion (``what`` names the left panel).  Returns the report's video records.

    Raises:
        RenderError: no clips.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    videos = []
    for clip in clips:
        other = None if reference is None else reference(clip.clip_id)
        for motion in clip.motions:
            panels = [Panel(label=clip.clip_id if other is None else f"{what}\n{clip.clip_id}", qpos=motion.qpos,
                            fps=clip.fps)]
            if other is not None:
                panels.append(Panel(label="reference", qpos=other.motions[0].qpos, fps=other.fps))
            video = render_video(out / f"{motion.name}.mp4", panels, robot=robot, audio=clip.audio,
                                 sample_rate=clip.sample_rate, words=clip.words, config=config,
                                 max_seconds=max_seconds, poster=True, progress=progress,
                                 description=f"render {motion.name}")
            clip_seconds = len(motion.qpos) / clip.fps
            say(f"wrote {video.path} ({video.frames} frames at {video.fps:g} fps = {video.duration_s:.2f} s of the "
                f"clip's {clip_seconds:.2f} s, with speech; {video.renderer}; {video.seconds:.1f} s)")
            videos.append({"clip_id": clip.clip_id, "sample": motion.sample, **video.to_dict(),
                           "clip_seconds": clip_seconds, "sha256": file_sha256(video.path)})
    if not videos:
        raise RenderError("no clips to render: check --split and --clips")
    (out / REPORT_NAME).write_text(json.dumps({"source": dict(source or {}), "compare": reference is not None,
                                               "config": config.to_dict(), "max_seconds": max_seconds,
                                               "robot_asset_sha256": robot.asset.sha256, "videos": videos},
                                              indent=1) + "\n")
    return videos
