"""``beat2g1 filter``: the statistics stage and the decisions for a folder of retargeted clips.

:func:`filter_folder` reads the output of ``beat2g1 retarget`` (``<clip_id>.npz`` qpos +
``<clip_id>.json``), computes every filter's statistics with the build's per-clip statistics function
(:func:`filters.statistics.motion_statistics`), writes ``OUT/statistics.parquet`` (all clips, kept and
dropped, with the filter configuration and robot hash; what ``beat2g1 ablate`` reads) and, beside each
clip, ``<clip_id>.decision.json`` with keep/drop and every failed rule's statistic and threshold.  A
clip that fails with one of :data:`beat2g1.quarantine.ITEM_ERRORS` is quarantined
(:class:`beat2g1.quarantine.Quarantined`, stage ``"statistics"``, as in ``beat2g1 build``); the run goes on.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.motion import RobotMotion
from beat2g1.quarantine import ITEM_ERRORS, Quarantined
from beat2g1.robot import load_g1
from filters.config import FilterConfig, load_config
from filters.decide import Decision, decide
from filters.statistics import StatisticsTable, metadata_row, motion_statistics

DECISION_SUFFIX = ".decision.json"
STAGE = "statistics"


def retargeted_clips(folder: str | os.PathLike[str]) -> list[Path]:
    """Metadata JSON paths of the retargeted clips in ``folder`` (decision files excluded), sorted."""
    return sorted(p for p in Path(folder).glob("*.json") if not p.name.endswith(DECISION_SUFFIX))


def filter_folder(g1: str | os.PathLike[str], out: str | os.PathLike[str], config: FilterConfig | None = None,
                  progress: bool = True) -> tuple[StatisticsTable, list[Decision], list[Quarantined]]:
    """Statistics and decisions for ``g1/clips``; returns the table, the decisions and the quarantined clips.

    Raises:
        ValueError: no clip of ``g1/clips`` could be read.
    """
    from rich.progress import track

    config = config or load_config()
    robot = load_g1()
    clips_dir = Path(g1) / "clips"
    rows, decisions, quarantined = [], [], []
    paths = retargeted_clips(clips_dir)
    for path in track(paths, description="filter statistics") if progress else paths:
        try:
            record = json.loads(path.read_text())["clip"]
            with np.load(path.with_suffix(".npz")) as data:
                motion = RobotMotion.from_qpos(data["qpos"], float(data["fps"]))
            statistics = motion_statistics(motion, record["audio_seconds"], config, robot)
            row = metadata_row(record["clip_id"], record["speaker"], record["split"] or "", motion.duration,
                               float(record["audio_seconds"])) | statistics
        except ITEM_ERRORS as error:
            quarantined.append(Quarantined.of(STAGE, path.stem, error))
            continue
        decision = decide(row, config)
        with atomic_path(clips_dir / f"{record['clip_id']}{DECISION_SUFFIX}") as tmp:
            tmp.write_text(decision.to_json() + "\n")
        rows.append(row)
        decisions.append(decision)
    if not rows:
        raise ValueError(f"{clips_dir}: no readable retargeted clips; run `beat2g1 retarget` first")
    table = StatisticsTable.from_rows(rows, config, robot.asset.sha256)
    Path(out).mkdir(parents=True, exist_ok=True)
    table.write_parquet(Path(out) / "statistics.parquet")
    return table, decisions, quarantined
