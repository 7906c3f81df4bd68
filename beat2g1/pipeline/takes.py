"""The segment stage of a BEAT2 take: read it, cut it at pauses, write its clips into a cache entry.

The entry holds every clip's files (:func:`beat2g1.clip_files.write_clip`: ``<clip_id>.npz/.wav/.json``) and
``take.json`` (``clips``: the clip ids in order; ``dropped``: the word runs segmentation could not turn into clips).
Its output depends on the take's three files, its take id (clip ids, speaker and emotion are named after it) and
its split from the corpus CSV (written into every clip record): :func:`segment_inputs` lists all of them for the
key, so a copied take (same bytes, another name) gets its own entry.
"""

from __future__ import annotations

import json
from pathlib import Path

from beat2g1.beat2 import TakeFiles, load_take
from beat2g1.clip_files import write_clip
from beat2g1.hashing import file_sha256
from beat2g1.segment import SegmentConfig, segment_take

#: Name of the index file of a segment entry.
TAKE_INDEX = "take.json"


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


def write_take_index(folder: Path, clips: list[str], dropped: list[dict]) -> None:
    """``take.json`` of a segment entry: its clip ids in order and its dropped word runs."""
    (folder / TAKE_INDEX).write_text(json.dumps({"clips": clips, "dropped": dropped}, indent=1) + "\n")


def read_take_index(folder: Path) -> dict:
    """``{"clips": [...], "dropped": [...]}`` of a segment entry."""
    return json.loads((folder / TAKE_INDEX).read_text())
