"""A third build source, for the tests only: what adding a source takes is this one module.

Layout: a flat folder of ``<speaker>__<name>.npz`` SMPL-X motions in BEAT2's npz layout (no audio, no words).  Each
file is one take (id ``<speaker>__<name>``), cut into consecutive windows of ``window`` frames (a shorter rest is
dropped); every clip gets a silent audio track of its length.  ``--split csv`` reads ``splits.txt`` (``<take> <split>``
per line).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from beat2g1.beat2 import AUDIO_SAMPLE_RATE, Audio, load_motion
from beat2g1.clip_files import UNKNOWN_EMOTION, ClipRecord, write_clip
from beat2g1.errors import FieldError
from beat2g1.hashing import file_sha256
from beat2g1.pipeline.source import Discovery, Take
from beat2g1.pipeline.takes import write_take_index
from beat2g1.segment import SegmentConfig


class ToyFileError(FieldError):
    """A toy file whose name does not say its speaker."""


@dataclass(frozen=True)
class ToySource:
    """The toy layout (module docstring) under ``root``."""

    root: str | os.PathLike[str]
    window: int = 90
    kind = "toy-windows"
    code = ("tests.pipeline.toy_source",)
    covers = "the file and its take id"

    def discover(self) -> Discovery:
        takes, problems = [], []
        for path in sorted(Path(self.root).glob("*.npz")):
            speaker, separator, _ = path.stem.partition("__")
            if not separator:
                problems.append(ToyFileError(path, "file name", "has no '__' after the speaker",
                                             "name it <speaker>__<name>.npz"))
                continue
            takes.append(Take(path.stem, speaker, path))
        return Discovery(tuple(takes), tuple(problems))

    def listed_splits(self, takes: Sequence[Take]) -> Mapping[str, str]:
        lines = (Path(self.root) / "splits.txt").read_text().split("\n")
        return dict(line.split() for line in lines if line.strip())

    def segment_config(self, segment: SegmentConfig) -> dict:
        return {"source": self.kind, "window": self.window, "fps": segment.fps}

    def segment_inputs(self, take: Take, body_model_sha256: str) -> tuple[str, ...]:
        return file_sha256(take.files), take.id

    def segment(self, take: Take, segment: SegmentConfig, folder: Path, body_model: Callable[[], Any]) -> None:
        motion = load_motion(take.files)
        clips = []
        for start in range(0, motion.num_frames - self.window + 1, self.window):
            record = ClipRecord(clip_id=f"{take.id}-{start:06d}", take=take.id, speaker=take.speaker,
                                emotion=UNKNOWN_EMOTION, split=None, start_frame=start, end_frame=start + self.window,
                                words=(), reasons=())
            silence = Audio(np.zeros(round(self.window / segment.fps * AUDIO_SAMPLE_RATE), np.float32),
                            AUDIO_SAMPLE_RATE)
            write_clip(folder, record, motion.slice(start, start + self.window), silence)
            clips.append(record.clip_id)
        write_take_index(folder, clips, [])

    def describe(self) -> dict:
        return {"kind": self.kind, "window": self.window}
