"""``beat2g1 filter``: the statistics stage and the decisions for a folder of retargeted clips.

:func:`filter_folder` reads the output of ``beat2g1 retarget`` (``<clip_id>.npz`` qpos +
``<clip_id>.json``), computes every filter's statistics with the build's per-clip statistics function
(:func:`filters.statistics.motion_statistics`), writes ``OUT/statistics.parquet`` (all clips, kept and
dropped, with the filter configuration and robot hash; what ``beat2g1 ablate`` reads) and, beside each
clip, ``<clip_id>.decision.json`` with keep/drop and every failed rule's statistic and threshold.  A
clip that fails with one of :data:`beat2g1.quarantine.QUARANTINED` (an unreadable clip is a
:class:`beat2g1.clip_files.ClipFileError`) is quarantined (:class:`beat2g1.quarantine.Quarantined`, stage
``"statistics"``, as in ``beat2g1 build``); the run goes on; anything else is a bug and stops it.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.clip_files import ClipFileError
from beat2g1.motion import RobotMotion
from beat2g1.progress import track
from beat2g1.quarantine import QUARANTINED, Quarantined, note_item
from beat2g1.robot import load_g1
from filters.config import FilterConfig, load_config
from filters.decide import Decision, decide
from filters.statistics import StatisticsTable, metadata_row, motion_statistics

DECISION_SUFFIX = ".decision.json"
STAGE = "statistics"


def retargeted_clips(folder: str | os.PathLike[str]) -> list[Path]:
    """Metadata JSON paths of the retargeted clips in ``folder`` (decision files excluded), sorted."""
    return sorted(p for p in Path(folder).glob("*.json") if not p.name.endswith(DECISION_SUFFIX))


def read_retargeted_clip(path: Path) -> tuple[dict, RobotMotion]:
    """The clip record and canonical motion of a ``beat2g1 retarget`` clip (its ``.json`` and ``.npz``).

    Raises:
        ClipFileError: either file is missing or unreadable, or lacks a field.
    """
    fix = "re-run `beat2g1 retarget` for it, or remove it"
    try:
        record = json.loads(path.read_text())["clip"]
        with np.load(path.with_suffix(".npz")) as data:
            motion = RobotMotion.from_qpos(data["qpos"], float(data["fps"]))
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as error:  # the files' content, read here
        raise ClipFileError(path, "retargeted clip", f"cannot be read ({type(error).__name__}: {error})", fix) \
            from error
    missing = [key for key in ("clip_id", "speaker", "split", "audio_seconds") if key not in record]
    if missing:
        raise ClipFileError(path, "clip", f"has no field {missing[0]!r}", fix)
    return record, motion


def filter_folder(g1: str | os.PathLike[str], out: str | os.PathLike[str], config: FilterConfig | None = None,
                  progress: bool = True) -> tuple[StatisticsTable, list[Decision], list[Quarantined]]:
    """Statistics and decisions for ``g1/clips``; returns the table, the decisions and the quarantined clips.

    Raises:
        ClipFileError: no clip of ``g1/clips`` could be read.
    """
    config = config or load_config()
    robot = load_g1()
    clips_dir = Path(g1) / "clips"
    rows, decisions, quarantined = [], [], []
    for path in track(retargeted_clips(clips_dir), "filter statistics", enabled=progress):
        try:
            record, motion = read_retargeted_clip(path)
            statistics = motion_statistics(motion, record["audio_seconds"], config, robot)
        except QUARANTINED as error:
            quarantined.append(Quarantined.of(STAGE, path.stem, error))
            continue
        except Exception as error:
            note_item(error, STAGE, path.stem)
            raise
        row = metadata_row(record["clip_id"], record["speaker"], record["split"] or "", motion.duration,
                           float(record["audio_seconds"])) | statistics
        decision = decide(row, config)
        with atomic_path(clips_dir / f"{record['clip_id']}{DECISION_SUFFIX}") as tmp:
            tmp.write_text(decision.to_json() + "\n")
        rows.append(row)
        decisions.append(decision)
    if not rows:
        raise ClipFileError(clips_dir, "clips", "no retargeted clip can be read", "run `beat2g1 retarget` first")
    table = StatisticsTable.from_rows(rows, config, robot.asset.sha256)
    Path(out).mkdir(parents=True, exist_ok=True)
    table.write_parquet(Path(out) / "statistics.parquet")
    return table, decisions, quarantined
