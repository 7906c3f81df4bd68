"""The table as downloads: ``results.json`` and ``results.csv`` (all groups, one row per entry, with group keys)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from leaderboard.columns import Column
from leaderboard.model import Result
from leaderboard.paper import Paper
from leaderboard.table import Group

FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def table_rows(groups: list[Group], results: dict[str, Result], columns: tuple[Column, ...]) -> list[dict[str, Any]]:
    """One flat record per entry, in display order, with its group keys and every metric's value and interval."""
    records = []
    for group in groups:
        for row in group.rows:
            result = results[row.id]
            record: dict[str, Any] = {
                "group": group.key.slug,
                "benchmark_version": group.key.benchmark_version,
                "encoder_sha256": group.key.encoder_sha256,
                "manifest_sha256": group.key.manifest_sha256,
                "split": group.key.split,
                "clip_ids_sha256": group.key.clip_ids_sha256,
                "entry_id": row.id,
                "kind": row.kind,
                "ranked": row.ranked,
                "method": row.method,
                "authors": "; ".join(row.authors),
                "coverage_fraction": result.raw["coverage"]["fraction"],
            }
            for column, cell in zip(columns, row.cells, strict=True):
                metric = result.metrics.get(column.key)
                interval = metric.interval if metric is not None else None
                low, high = interval if interval is not None else (None, None)
                record[column.key] = cell.value
                record[f"{column.key}_low"] = low
                record[f"{column.key}_high"] = high
                record[f"{column.key}_mark"] = cell.mark.value if cell.mark else None
            records.append(record)
    return records


def write_json(path: Path, records: list[dict[str, Any]], paper: Paper) -> Path:
    """``results.json``: the entries plus the paper's figures under a separate, clearly labelled key."""
    document = {
        "result_format_version": 1,
        "entries": records,
        "paper_reported_not_reproduced": {
            "citation": paper.citation,
            "note": paper.note,
            "tables": [{"id": t.id, "caption": t.caption,
                        "rows": [{"method": r.method, **{k: r.value(k) for k in t.columns}} for r in t.rows]}
                       for t in paper.tables],
        },
    }
    text = json.dumps(document, indent=1, ensure_ascii=False)
    # Same data, but never a raw tag if a browser shows the file: < > & as JSON escapes.
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    path.write_text(text + "\n", encoding="utf-8")
    return path


def _csv_cell(value: Any) -> Any:
    """Numbers as is, None empty; text that a spreadsheet would run as a formula gets a leading apostrophe."""
    if value is None:
        return ""
    if isinstance(value, str) and value.startswith(FORMULA_START):
        return "'" + value
    return value


def write_csv(path: Path, records: list[dict[str, Any]]) -> Path:
    """``results.csv``: the same records as :func:`write_json`'s ``entries`` (UTF-8, header row)."""
    fields = list(records[0]) if records else ["group", "entry_id"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for record in records:
        writer.writerow({k: _csv_cell(v) for k, v in record.items()})
    path.write_text(buffer.getvalue(), encoding="utf-8")
    return path
