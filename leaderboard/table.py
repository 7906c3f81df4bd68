"""Comparability groups and their tables: rows, cells, marks; reference rows listed first and never ranked."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from leaderboard.columns import Column
from leaderboard.model import GroupKey, Result
from leaderboard.ranking import Mark, rank_marks


@dataclass(frozen=True)
class Cell:
    """One metric value as shown: text at the column's precision, interval, mark, and the hover details."""

    key: str
    value: float | None
    text: str
    interval: str | None
    mark: Mark | None
    title: str
    self_reported: bool


@dataclass(frozen=True)
class Row:
    """One entry's row in its group's table."""

    id: str
    method: str
    kind: str
    authors: tuple[str, ...]
    href: str
    ranked: bool
    status: str
    cells: tuple[Cell, ...]


@dataclass(frozen=True)
class Group:
    """One (benchmark version, encoder, dataset split) table; only rows of one group are ever ranked together."""

    key: GroupKey
    encoder: dict[str, Any]
    dataset: dict[str, Any]
    reference: tuple[Row, ...]
    ranked: tuple[Row, ...]
    unranked: tuple[Row, ...]

    @property
    def rows(self) -> tuple[Row, ...]:
        """Every row in display order: reference, ranked, then unranked (partial coverage)."""
        return self.reference + self.ranked + self.unranked


def fmt(value: float | None, decimals: int) -> str:
    """A number at ``decimals`` places, ``—`` for a missing value."""
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{decimals}f}"


def _cell(result: Result, column: Column, mark: Mark | None) -> Cell:
    metric = result.metrics.get(column.key)
    if metric is None:
        return Cell(column.key, None, fmt(None, column.decimals), None, None, "not in this result file", False)
    interval = None
    if metric.interval is not None:
        interval = f"{fmt(metric.interval[0], column.decimals)}–{fmt(metric.interval[1], column.decimals)}"
    parts = []
    if metric.value is not None and interval is not None:
        parts.append(f"95% interval {interval}")
    if metric.interval_method:
        parts.append(metric.interval_method)
    if metric.n is not None:
        parts.append(f"N = {metric.n}")
    if metric.source == "self-reported":
        parts.append("self-reported by the submitter")
    if metric.note:
        parts.append(metric.note)
    return Cell(column.key, metric.value, fmt(metric.value, column.decimals), interval, mark, "; ".join(parts),
                metric.source == "self-reported")


def _status(result: Result) -> str:
    if result.kind == "reference":
        return "reference (ground truth), not ranked"
    if not result.complete:
        c = result.raw["coverage"]
        return f"partial coverage ({c['clips_scored']}/{c['clips_in_split']} clips), not ranked"
    return result.kind


def _fgd_order(result: Result) -> tuple[int, float, str, str]:
    value = result.metrics["fgd"].value if "fgd" in result.metrics else None
    return (value is None, value if value is not None else 0.0, result.entry["method"].casefold(), result.id)


def _value(result: Result, key: str) -> float | None:
    metric = result.metrics.get(key)
    return None if metric is None else metric.value


def _rows(results: list[Result], ranked: bool, columns: tuple[Column, ...]) -> tuple[Row, ...]:
    ordered = sorted(results, key=_fgd_order)
    marks = {c.key: (rank_marks([_value(r, c.key) for r in ordered], c.direction, c.decimals) if ranked
                     else [None] * len(ordered)) for c in columns}
    return tuple(Row(r.id, r.entry["method"], r.kind, tuple(r.entry["authors"]), f"entries/{r.id}.html", ranked,
                     _status(r), tuple(_cell(r, c, marks[c.key][k]) for c in columns))
                 for k, r in enumerate(ordered))


def build_groups(results: list[Result], columns: tuple[Column, ...]) -> list[Group]:
    """Split results into comparability groups (newest benchmark version first) and rank inside each group;
    every row has one cell per column of ``columns`` (:func:`leaderboard.columns.table_columns`)."""
    by_key: dict[GroupKey, list[Result]] = {}
    for result in results:
        by_key.setdefault(result.group_key, []).append(result)
    groups = []
    for key in sorted(by_key, key=lambda k: (-k.benchmark_version, k.encoder_sha256, k.manifest_sha256, k.split,
                                             k.clip_ids_sha256)):
        members = by_key[key]
        first = members[0].raw
        groups.append(Group(key, first["encoder"], first["dataset"],
                            _rows([r for r in members if r.kind == "reference"], False, columns),
                            _rows([r for r in members if r.ranked], True, columns),
                            _rows([r for r in members if r.kind != "reference" and not r.ranked], False, columns)))
    return groups
