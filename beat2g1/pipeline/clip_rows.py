"""The statistics stage of ``beat2g1 build``: one retarget entry -> ``row.json`` of every filter's statistics.

``row.json`` holds ``audio_seconds`` (the clip's WAV length, seconds) and :func:`filters.statistics.clip_statistics`
of the canonical motion: every registered filter's statistics and the parameters they were computed with.
"""

from __future__ import annotations

import json
from pathlib import Path

import soundfile

from beat2g1.pipeline.retargeting import load_retargeted
from filters.clip import ClipKinematics
from filters.config import FilterConfig
from filters.statistics import clip_statistics

ROW_FILE = "row.json"


def statistics_entry(filters: FilterConfig, segment_dir: Path, clip_id: str, retarget_dir: Path,
                     folder: Path) -> None:
    """Compute clip ``clip_id``'s statistics row into cache entry ``folder``."""
    motion = load_retargeted(retarget_dir)[0]
    audio_seconds = soundfile.info(str(segment_dir / f"{clip_id}.wav")).duration
    row = clip_statistics(ClipKinematics.from_motion(motion, audio_seconds), filters)
    (folder / ROW_FILE).write_text(json.dumps({"audio_seconds": audio_seconds, **row}) + "\n")


def read_row(folder: Path) -> dict:
    """The ``row.json`` of a statistics entry."""
    return json.loads((folder / ROW_FILE).read_text())
