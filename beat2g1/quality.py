"""Quality filtering of retargeted clips: statistics once per clip, decisions from the thresholds.

``filter_folder`` reads the output of ``beat2g1 retarget`` (``<clip_id>.npz`` qpos + ``<clip_id>.json``),
computes every filter's statistics, writes ``OUT/statistics.parquet`` (all clips, kept and dropped, with
the filter configuration and robot hash; what ``beat2g1 ablate`` reads) and, beside each clip,
``<clip_id>.decision.json`` with keep/drop and every failed rule's statistic and threshold.  A clip whose
files cannot be read is quarantined with its error; the run goes on.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.motion import RobotMotion
from beat2g1.robot import load_g1
from filters import ClipKinematics, Decision, FilterConfig, StatisticsTable, clip_row, decide, load_config

DECISION_SUFFIX = ".decision.json"


def retargeted_clips(folder: str | os.PathLike[str]) -> list[Path]:
    """Metadata JSON paths of the retargeted clips in ``folder`` (decision files excluded), sorted."""
    return sorted(p for p in Path(folder).glob("*.json") if not p.name.endswith(DECISION_SUFFIX))


def filter_folder(g1: str | os.PathLike[str], out: str | os.PathLike[str], config: FilterConfig | None = None,
                  progress: bool = True) -> tuple[StatisticsTable, list[Decision], list[dict]]:
    """Statistics and decisions for ``g1/clips``; returns the table, the decisions and quarantined clips."""
    from rich.progress import track

    config = config or load_config()
    robot = load_g1()
    clips_dir = Path(g1) / "clips"
    rows, decisions, quarantined = [], [], []
    paths = retargeted_clips(clips_dir)
    for path in track(paths, description="filter statistics") if progress else paths:
        try:
            meta = json.loads(path.read_text())
            with np.load(path.with_suffix(".npz")) as data:
                motion = RobotMotion.from_qpos(data["qpos"], float(data["fps"]))
            record = meta["clip"]
            clip = ClipKinematics.from_motion(motion, record["audio_seconds"], robot)
            row = clip_row(record["clip_id"], record["speaker"], record["split"] or "", clip, config)
        except (ValueError, OSError, KeyError) as error:
            quarantined.append({"clip_id": path.stem, "error": f"{type(error).__name__}: {error}"})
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
