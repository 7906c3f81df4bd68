"""Best / second-best marks per column, with ties at the displayed precision and null values never marked."""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum


class Mark(StrEnum):
    """How a cell is highlighted: bold (best) or underlined (second best)."""

    BEST = "best"
    SECOND = "second"


def rank_marks(values: Sequence[float | None], direction: str, decimals: int) -> list[Mark | None]:
    """Mark the best and second-best distinct values of one column.

    Values are compared at ``decimals`` places (the displayed precision), so entries that look equal share a mark:
    every entry tied for the best value is BEST and every entry with the next distinct value is SECOND. ``None``
    (not computed) is never marked. ``direction`` is ``"lower"`` or ``"higher"`` (which is better).
    """
    if direction not in ("lower", "higher"):
        raise ValueError(f"direction must be 'lower' or 'higher', not {direction!r}")
    shown = [None if v is None else round(float(v), decimals) for v in values]
    distinct = sorted({v for v in shown if v is not None}, reverse=direction == "higher")
    marks: dict[float, Mark] = {}
    if distinct:
        marks[distinct[0]] = Mark.BEST
    if len(distinct) > 1:
        marks[distinct[1]] = Mark.SECOND
    return [None if v is None else marks.get(v) for v in shown]
