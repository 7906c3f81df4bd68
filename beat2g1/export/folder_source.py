"""An export folder read back as :class:`~beat2g1.export.ExportClip` (what ``beat2g1 render`` shows of an export):
``export_manifest.json``, each clip's ``<clip>.json`` (words, transcript, source, its motions with their rates) and
``<clip>.wav``, and the motion files themselves: mjlab ``.npz`` (read without pickle; the pelvis is body 0) and
LAFAN1-style ``.csv``.  GMR's format is a pickle, which the toolkit never loads: such a folder is refused with the
way round it (export the same clips as mjlab or csv)."""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import soundfile as sf

from beat2g1.export.export import EXPORT_MANIFEST, ExportClip, ExportError, ExportMotion
from beat2g1.export.lafan_csv import read_csv
from beat2g1.export.tracking import qpos_from_mjlab


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise ExportError(f"SOURCE: {path}: cannot be read as JSON ({error}); export the clips again") from None


def _motion(folder: Path, file: str, fmt: str) -> np.ndarray:
    path = folder / Path(file).name
    try:
        if fmt == "mjlab":
            with np.load(path, allow_pickle=False) as data:
                return qpos_from_mjlab({key: data[key] for key in ("joint_pos", "body_pos_w", "body_quat_w")})
        return read_csv(path)
    except (OSError, KeyError, ValueError) as error:
        raise ExportError(f"SOURCE: {path}: cannot read the {fmt} motion ({error}); export the clip again") from None


def _clip(folder: Path, record: dict, samples: int | str) -> ExportClip:
    fmt = record["format"]
    motions = [m for m in record["motions"] if samples == "all" or m["sample"] < int(samples)]
    rates = {float(m["fps"]) for m in motions}
    if len(rates) != 1:
        raise ExportError(f"SOURCE: {folder / record['clip_id']}.json: motions at several rates {sorted(rates)}")
    audio, rate = sf.read(folder / record["audio"]["file"], dtype="float32", always_2d=False)
    source = record["source"]
    frames = record.get("source_frames", {})
    return ExportClip(record["clip_id"], record.get("speaker", ""), record.get("take", ""),
                      int(frames.get("start", 0)), int(frames.get("end", 0)), record.get("transcript", ""),
                      tuple((w["text"], float(w["start"]), float(w["end"])) for w in record.get("words", ())),
                      audio, int(rate), rates.pop(),
                      tuple(ExportMotion(Path(m["file"]).stem, int(m["sample"]), _motion(folder, m["file"], fmt))
                            for m in motions), {"split": source.get("split")})


class ExportFolderSource:
    """A folder written by ``beat2g1 export`` (it has ``export_manifest.json``), in the mjlab or csv format."""

    kind = "an export folder (export_manifest.json)"

    def matches(self, folder: Path) -> bool:
        return (folder / EXPORT_MANIFEST).is_file()

    def open(self, folder: Path, *, dataset: str | None, split: str | None, clip_ids: Sequence[str] | None,
             samples: int | str) -> tuple[Iterator[ExportClip], dict]:
        """The exported clips of ``split`` / ``clip_ids``, with the first ``samples`` motions of each.

        Raises:
            ExportError: a GMR export, ``--dataset`` given, an unknown clip, an unreadable file.
        """
        manifest = _read_json(folder / EXPORT_MANIFEST)
        if manifest.get("format") not in ("mjlab", "csv"):
            raise ExportError(f"SOURCE: {folder} holds {manifest.get('format')!r} files (pickles, which beat2g1 "
                              "never loads); export the same clips with --format mjlab or csv and use that folder")
        if dataset is not None:
            raise ExportError("--dataset: SOURCE is an export folder, which carries its own speech; drop --dataset")
        known = list(manifest["clips"])
        missing = [c for c in clip_ids or () if c not in known]
        if missing:
            raise ExportError(f"--clips: {len(missing)} clip id(s) not in {folder}: {', '.join(missing[:5])}")
        records = [_read_json(folder / f"{c}.json") for c in (clip_ids or known)]
        if split is not None:
            records = [r for r in records if r["source"].get("split") == split]
        return (_clip(folder, r, samples) for r in records), {"kind": "export", "path": str(folder),
                                                               "format": manifest["format"],
                                                               "source": manifest.get("source", {})}


#: The export-folder source of ``beat2g1 render``.
EXPORT_FOLDER = ExportFolderSource()
