"""The index of a segment entry, whatever its source: ``take.json`` beside the clips of one take.

``clips``: the clip ids in order; ``dropped``: the word runs (or other material) segmentation could not turn into
clips.  Every source's first stage writes it (:func:`write_take_index`); the build reads it to walk the clips.
"""

from __future__ import annotations

import json
from pathlib import Path

#: Name of the index file of a segment entry.
TAKE_INDEX = "take.json"


def write_take_index(folder: Path, clips: list[str], dropped: list[dict]) -> None:
    """``take.json`` of a segment entry: its clip ids in order and its dropped word runs."""
    (folder / TAKE_INDEX).write_text(json.dumps({"clips": clips, "dropped": dropped}, indent=1) + "\n")


def read_take_index(folder: Path) -> dict:
    """``{"clips": [...], "dropped": [...]}`` of a segment entry."""
    return json.loads((folder / TAKE_INDEX).read_text())
