"""Duration filter: audio and motion lengths of a clip must agree (paper: at most one motion frame apart).

With ``T`` motion frames at ``fps`` and ``A`` seconds of audio:

    frame_difference = | A fps - T |      frames (rounded to 1e-9 frame, so that 301/30 s vs 300 frames is 1)

Statistics: ``motion_frames``, ``audio_frames`` (``A fps``, fractional) and ``frame_difference``.
"""

from __future__ import annotations

from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter
from filters.rules import Rule


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip duration statistics (module docstring); the filter has no parameters."""
    audio_frames = clip.audio_seconds * clip.fps
    return {
        "duration.motion_frames": clip.num_frames,
        "duration.audio_frames": float(audio_frames),
        "duration.frame_difference": round(abs(audio_frames - clip.num_frames), 9),
    }


FILTER = Filter(
    name="duration",
    statistics=statistics,
    rules=(
        Rule(key="frame_difference", default=1.0, unit="frames", meaning="audio and motion lengths differ",
             why="the paper keeps pairs whose audio and motion durations differ by at most one frame"),
    ),
)
