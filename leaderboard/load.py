"""Read result files from a folder: schema validation, id checks, duplicate ids, per-clip and preview path safety."""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from leaderboard.model import Metric, Preview, Result
from leaderboard.schema import validate

#: Entry ids become file names; nothing else is accepted.
ENTRY_ID = re.compile(r"[a-z0-9][a-z0-9-]*")
MAX_RESULT_BYTES = 8 * 1024 * 1024
MAX_PREVIEW_BYTES = 32 * 1024 * 1024


@dataclass(frozen=True)
class Skipped:
    """A result file that was not rendered, and why (the message names the file and the failing field)."""

    file: str
    reason: str

    def __str__(self) -> str:
        return f"skipped {self.file}: {self.reason}"


@dataclass
class Loaded:
    """Everything read from a results folder."""

    results: list[Result] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


class _Reject(ValueError):
    """A result file is unusable; the message says why."""


def _no_constants(name: str) -> Any:
    raise _Reject(f"not valid JSON: {name} is not a JSON number")


def _inside(folder: Path, relative: str) -> Path | None:
    """``folder/relative`` resolved, or None when it (or a symlink on the way) leaves ``folder``."""
    base = folder.resolve()
    candidate = (folder / relative).resolve()
    return candidate if candidate.is_relative_to(base) and candidate != base else None


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _head(path: Path, size: int = 12) -> bytes:
    with path.open("rb") as handle:
        return handle.read(size)


#: What each preview suffix must start with (its file signature): the page embeds only files that are what they say.
_SIGNATURES = {
    ".webp": lambda h: h[:4] == b"RIFF" and h[8:12] == b"WEBP",
    ".mp4": lambda h: h[4:8] == b"ftyp",  # an ISO base media file: its first box is ftyp
    ".jpg": lambda h: h[:3] == b"\xff\xd8\xff",
    ".png": lambda h: h[:8] == b"\x89PNG\r\n\x1a\n",
}


def _is_media(path: Path) -> bool:
    """Whether ``path`` has the signature of its suffix (:data:`_SIGNATURES`) and at most :data:`MAX_PREVIEW_BYTES`."""
    check = _SIGNATURES.get(path.suffix)
    return check is not None and path.stat().st_size <= MAX_PREVIEW_BYTES and check(_head(path))


def _metrics(raw: dict[str, Any]) -> dict[str, Metric]:
    metrics = {}
    for key, m in raw["metrics"].items():
        interval = tuple(m["interval"]) if m["interval"] is not None else None
        if interval is not None and interval[0] > interval[1]:
            raise _Reject(f"field metrics.{key}.interval: low {interval[0]} is above high {interval[1]}")
        metrics[key] = Metric(key, m["label"], m["group"], m["direction"], m["unit"], m["value"], interval,
                              m["interval_method"], m["n"], m["version"], m["parameters"], m["source"], m["note"])
    return metrics


def read_document(path: Path) -> Any:
    """The JSON document of a result file, read safely (size cap, UTF-8, no NaN/Infinity); not yet schema-checked.

    Raises:
        ValueError: the file is too large, not UTF-8 or not JSON (the message says where).
    """
    if path.stat().st_size > MAX_RESULT_BYTES:
        raise _Reject(f"file is larger than {MAX_RESULT_BYTES} bytes")
    try:
        return json.loads(path.read_bytes().decode("utf-8"), parse_constant=_no_constants)
    except UnicodeDecodeError as error:
        raise _Reject(f"not UTF-8 ({error.reason} at byte {error.start})") from None
    except json.JSONDecodeError as error:
        raise _Reject(f"not valid JSON: {error.msg} at line {error.lineno} column {error.colno}") from None


def _parse(path: Path) -> dict[str, Any]:
    document = read_document(path)
    problems = validate(document)
    if problems:
        more = len(problems) - 1
        extra = f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""
        raise _Reject(f"fails the result schema: {problems[0]}{extra}")
    if not ENTRY_ID.fullmatch(document["entry"]["id"]):
        raise _Reject("field entry.id: not of the form [a-z0-9][a-z0-9-]*")
    return document


@dataclass(frozen=True)
class Attachments:
    """A result's files that passed the path and content checks (the per-clip Parquet, the previews), and a
    ``(field, message)`` pair for each one refused or left out (the field of the result JSON that names it)."""

    per_clip: Path | None
    previews: tuple[Preview, ...]
    problems: tuple[tuple[str, str], ...]


def attachments(path: Path, raw: dict[str, Any]) -> Attachments:
    """The files the schema-valid result ``raw`` (read from ``path``) names, checked (module docstring)."""
    folder, problems = path.parent, []
    per_clip = _inside(folder, raw["per_clip"]["file"])
    if per_clip is None:
        problems.append(("per_clip.file", "per_clip.file leaves the result folder; refused, no per-clip plots"))
    elif not per_clip.is_file():
        problems.append(("per_clip.file", f"per-clip file {raw['per_clip']['file']!r} is missing; no per-clip plots"))
        per_clip = None
    elif sha256_file(per_clip) != raw["per_clip"]["sha256"]:
        problems.append(("per_clip.sha256", "per-clip file does not match per_clip.sha256; no per-clip plots"))
        per_clip = None
    previews = []
    for k, item in enumerate(raw["previews"]):
        target = _inside(folder, item["file"])
        where = f"previews.{k}.file"
        if target is None:
            problems.append((where, f"{where} leaves the result folder; preview refused"))
        elif not target.is_file():
            problems.append((where, f"{where} {item['file']!r} is missing; preview left out"))
        elif not _is_media(target):
            kind = {".webp": "a WebP", ".mp4": "an MP4"}.get(target.suffix, target.suffix)
            problems.append((where, f"{where} is not {kind} file of at most {MAX_PREVIEW_BYTES} bytes; preview left "
                                    "out"))
        else:
            poster = _inside(folder, item["poster"]) if "poster" in item else None
            if "poster" in item and (poster is None or not poster.is_file() or not _is_media(poster)):
                problems.append((f"previews.{k}.poster", f"previews.{k}.poster is outside the folder, missing or not "
                                                         "an image; the video is shown without it"))
                poster = None
            previews.append(Preview(item["clip_id"], target, item["caption"], poster, item.get("frames"),
                                    item.get("fps")))
    return Attachments(per_clip, tuple(previews), tuple(problems))


def result_files(results_dir: Path) -> list[Path]:
    """Every ``*.json`` under ``results_dir`` (any depth), in sorted path order (which decides duplicate ids)."""
    return sorted((p for p in results_dir.rglob("*.json") if p.is_file()),
                  key=lambda p: p.relative_to(results_dir).as_posix())


def load_results(results_dir: str | Path) -> Loaded:
    """Read every result file under ``results_dir``; unusable files are skipped with a message, never half-read."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"results folder {results_dir} does not exist")
    loaded, seen = Loaded(), {}
    for path in result_files(results_dir):
        name = path.relative_to(results_dir).as_posix()
        try:
            raw = _parse(path)
            metrics = _metrics(raw)
        except _Reject as error:
            loaded.skipped.append(Skipped(name, str(error)))
            continue
        entry_id = raw["entry"]["id"]
        if entry_id in seen:
            loaded.skipped.append(Skipped(name, f"field entry.id: duplicate id {entry_id!r} (already used by "
                                                f"{seen[entry_id]})"))
            continue
        seen[entry_id] = name
        attached = attachments(path, raw)
        warnings = tuple(f"{name}: {message}" for _, message in attached.problems)
        loaded.warnings.extend(warnings)
        loaded.results.append(Result(path, raw, metrics, attached.previews, attached.per_clip, warnings))
    return loaded
