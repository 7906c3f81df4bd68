"""Utterance clips on disk: ``<clip_id>.npz`` (BEAT2 motion layout), ``.wav`` (float32) and ``.json``.

The JSON is written last, so a clip is complete exactly when its JSON exists; every file is written
atomically (temporary name, then rename), so an interrupted run never leaves a half-written clip.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from beat2g1.atomic import atomic_path
from beat2g1.beat2 import Audio, Beat2Motion, Word, load_audio, load_motion, save_audio, save_motion
from beat2g1.errors import FieldError

CLIP_FORMAT_VERSION = 1
#: ``clip.audio`` of a clip made from a motion-only file (SMPL-X parameters, no speech).
NO_AUDIO = "none"
#: ``clip.emotion`` of a clip made from a motion-only file.
UNKNOWN_EMOTION = "unknown"
_RESEGMENT = "re-run `beat2g1 segment` with this toolkit version"


class ClipFileError(FieldError):
    """A clip's JSON that cannot be read: unreadable, not JSON, another format version, a missing or malformed
    field."""


@dataclass(frozen=True)
class ClipRecord:
    """A clip's metadata (the ``.json``); times in seconds, frames at 30 fps."""

    clip_id: str
    take: str
    speaker: str
    emotion: str
    split: str | None
    start_frame: int
    end_frame: int
    words: tuple[Word, ...]   # relative to the clip onset
    reasons: tuple[str, ...]  # problems found when cutting; empty for a clean clip

    @property
    def transcript(self) -> str:
        return " ".join(w.text for w in self.words)

    def to_dict(self) -> dict:
        return {
            "format_version": CLIP_FORMAT_VERSION, "clip_id": self.clip_id, "take": self.take,
            "speaker": self.speaker, "emotion": self.emotion, "split": self.split,
            "start_frame": self.start_frame, "end_frame": self.end_frame, "transcript": self.transcript,
            "words": [[w.text, round(w.start, 6), round(w.end, 6)] for w in self.words],
            "reasons": list(self.reasons),
        }

    @classmethod
    def from_dict(cls, data: dict, source: str) -> ClipRecord:
        if data.get("format_version") != CLIP_FORMAT_VERSION:
            raise ClipFileError(source, "format_version", f"is {data.get('format_version')!r}, expected "
                                f"{CLIP_FORMAT_VERSION}", _RESEGMENT)
        try:
            return cls(
                clip_id=data["clip_id"], take=data["take"], speaker=data["speaker"], emotion=data["emotion"],
                split=data["split"], start_frame=int(data["start_frame"]), end_frame=int(data["end_frame"]),
                words=tuple(Word(str(t), float(a), float(b)) for t, a, b in data["words"]),
                reasons=tuple(data["reasons"]),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise ClipFileError(source, "record", f"missing or malformed field ({type(error).__name__}: {error})",
                                _RESEGMENT) from error


def _write_json(path: Path, data: dict) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1) + "\n")


def write_clip(folder: str | os.PathLike[str], record: ClipRecord, motion: Beat2Motion, audio: Audio,
               extra: Mapping | None = None) -> Path:
    """Write one clip's three files into ``folder``; returns the JSON path.

    ``extra`` adds JSON fields beside the record's (e.g. where a motion-only clip came from); :func:`read_clip`
    ignores them, so readers that need them read the JSON themselves.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_motion(folder / f"{record.clip_id}.npz", motion)
    save_audio(folder / f"{record.clip_id}.wav", audio, subtype="FLOAT")
    path = folder / f"{record.clip_id}.json"
    _write_json(path, record.to_dict() | dict(extra or {}))
    return path


def read_clip(json_path: str | os.PathLike[str]) -> tuple[ClipRecord, Beat2Motion, Audio]:
    """Read a clip written by :func:`write_clip` from its JSON path.

    Raises:
        ClipFileError: the JSON is unreadable or malformed; the npz and wav raise the BEAT2 loaders' errors.
    """
    path = Path(json_path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ClipFileError(path, "file", f"cannot be read as clip metadata ({error})", _RESEGMENT) from error
    record = ClipRecord.from_dict(data, str(path))
    return record, load_motion(path.with_suffix(".npz")), load_audio(path.with_suffix(".wav"))


def list_clips(folder: str | os.PathLike[str]) -> list[Path]:
    """JSON paths of the complete clips in ``folder``, sorted by clip id."""
    return sorted(Path(folder).glob("*.json"))
