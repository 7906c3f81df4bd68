"""BEAT2 trees as a build source (``beat2g1 build --beat2 DIR``): one take per ``{speaker}_{name}_{type}_{start}_{end}``
triple of motion ``.npz``, ``.wav`` and ``.TextGrid`` (:func:`beat2g1.beat2.discover`), cut into utterance clips at
speech pauses (:func:`beat2g1.segment.segment_take`).

The segment entry holds every clip's files (:func:`beat2g1.clip_files.write_clip`: ``<clip_id>.npz/.wav/.json``) and
``take.json`` (:mod:`beat2g1.pipeline.takes`).  Its output depends on the take's three files, its take id (clip ids,
speaker and emotion are named after it) and its split from the corpus CSV (written into every clip record):
:func:`segment_inputs` lists all of them for the key, so a copied take (same bytes, another name) gets its own
entry.  ``--split csv`` reads the corpus's ``train_test_split.csv`` (found by discovery); takes it does not list are
``unlisted``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from beat2g1.beat2 import TakeFiles, discover, load_take
from beat2g1.clip_files import write_clip
from beat2g1.hashing import file_sha256
from beat2g1.pipeline.source import Discovery, Take
from beat2g1.pipeline.takes import write_take_index
from beat2g1.segment import SegmentConfig, segment_take


def segment_inputs(files: TakeFiles) -> tuple[str, ...]:
    """Everything a take's segment entry depends on besides the code and the :class:`SegmentConfig`: the sha256 of
    its motion, audio and alignment files, its take id and its split (``""`` when the CSV does not list it)."""
    hashes = tuple(file_sha256(path) for path in (files.motion, files.audio, files.textgrid))
    return (*hashes, f"take={files.take_id}", f"split={files.split or ''}")


def segment_beat2_take(files: TakeFiles, config: SegmentConfig, folder: Path) -> None:
    """Write the clips of one take and its ``take.json`` into ``folder`` (see the module docstring).

    Raises:
        Beat2Error: a file of the take is unreadable or malformed (the loaders' typed errors name it).
    """
    clips, plan = segment_take(load_take(files), config)
    for clip in clips:
        write_clip(folder, clip.record, clip.motion, clip.audio)
    write_take_index(folder, [c.record.clip_id for c in clips],
                     [{"start": d.start, "end": d.end, "words": [w.text for w in d.words], "reason": d.reason}
                      for d in plan.dropped])


@dataclass(frozen=True)
class Beat2Source:
    """A BEAT2 tree: ``root`` is ``beat_english_v2.0.0/`` or its parent (module docstring)."""

    root: str | os.PathLike[str]
    kind = "beat2"
    code = ("beat2g1.pipeline.beat2_source",)
    covers = "the take's files, take id and split"

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root).absolute())  # workers may run elsewhere (Source)

    def discover(self) -> Discovery:
        corpus = discover(self.root)
        takes = (Take(str(files.take_id), files.take_id.speaker, files) for files in corpus.takes)
        return Discovery(tuple(sorted(takes, key=lambda take: take.id)), tuple(corpus.problems))

    def listed_splits(self, takes: Sequence[Take]) -> Mapping[str, str]:
        return {take.id: take.files.split for take in takes if take.files.split}

    def segment_config(self, segment: SegmentConfig) -> dict:
        return asdict(segment)

    def segment_inputs(self, take: Take, body_model_sha256: str) -> tuple[str, ...]:
        return segment_inputs(take.files)

    def segment(self, take: Take, segment: SegmentConfig, folder: Path, body_model: Callable[[], Any]) -> None:
        segment_beat2_take(take.files, segment, folder)

    def describe(self) -> dict:
        return {"kind": self.kind}
