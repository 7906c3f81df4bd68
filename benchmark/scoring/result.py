"""Result files (format version 1): ``NAME.json``, ``NAME.clips.parquet`` beside it, optional previews.

The JSON holds no timestamps, so scoring the same inputs twice gives byte-identical files.  The leaderboard
reads these files only (its JSON Schema is ``leaderboard/schema/result.schema.json``).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from beat2g1.atomic import atomic_path
from beat2g1.hashing import file_sha256
from benchmark.scoring.metric_set import METRIC_SET
from benchmark.scoring.score import ScoreResult

RESULT_SUFFIX = ".json"
PER_CLIP_SUFFIX = ".clips.parquet"
PREVIEWS_SUFFIX = ".previews"


def result_paths(out_json: str | os.PathLike[str]) -> tuple[Path, Path, Path]:
    """``(NAME.json, NAME.clips.parquet, NAME.previews/)`` for an output path ``NAME.json``."""
    out = Path(out_json)
    if out.suffix != RESULT_SUFFIX:
        raise ValueError(f"{out}: a result file name must end in {RESULT_SUFFIX} (e.g. results/my-method.json)")
    stem = out.with_suffix("")
    return out, stem.with_name(stem.name + PER_CLIP_SUFFIX), stem.with_name(stem.name + PREVIEWS_SUFFIX)


def write_result(result: ScoreResult, out_json: str | os.PathLike[str],
                 previews: Sequence[dict[str, str]] = ()) -> Path:
    """Write the per-clip Parquet, then the JSON that names it and its sha256 (atomically, in that order).

    ``previews`` are ``{"clip_id", "file", "caption"}`` entries already written under ``NAME.previews/``
    (``file`` relative to the JSON's folder).
    """
    out, per_clip, _ = result_paths(out_json)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(per_clip) as tmp:
        pq.write_table(result.per_clip, tmp, compression="zstd")
    record = {**result.record, "per_clip": {"file": per_clip.name, "sha256": file_sha256(per_clip)},
              "previews": list(previews)}
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1, ensure_ascii=False, allow_nan=False) + "\n",
                             encoding="utf-8")
    return out


def read_result(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A result JSON as a dict (no schema check; the leaderboard checks the schema)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def format_value(metric: dict[str, Any], digits: int = 3, separator: str = " ") -> str:
    """``value [low, high]`` for a table cell (``separator`` between), ``-`` when not computed."""
    value = metric.get("value")
    if value is None or not math.isfinite(value):
        return "-"
    text = f"{value:.{digits}f}"
    interval = metric.get("interval")
    if interval:
        text += f"{separator}[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"
    if metric.get("source") == "self-reported":
        text += " (self)"
    return text


def results_table(records: Sequence[dict[str, Any]], title: str = "beat2g1 benchmark"):
    """A :class:`rich.table.Table` with one row per result record, one column per registered metric (in
    registration order, the paper's first), 95% intervals; ``-`` for a metric a record does not have."""
    from rich.table import Table

    table = Table(title=title, show_lines=False)
    table.add_column("method")
    declared = tuple(METRIC_SET)
    for metric in declared:
        arrow = "↓" if metric.direction == "lower" else "↑"
        table.add_column(f"{metric.label} {arrow}" + (f"\n{metric.unit}" if metric.unit else ""), justify="right")
    for record in records:
        metrics = record["metrics"]
        table.add_row(record["entry"]["method"],
                      *(format_value(metrics.get(m.key, {}), separator="\n") for m in declared))
    if records:
        encoder = records[0]["encoder"]["sha256"][:12]
        table.caption = (f"{records[0]['dataset']['split']} split, {records[0]['coverage']['clips_in_split']} clips; "
                         f"FGD encoder {encoder}; 95% intervals in brackets")
    return table
