"""The table's metric columns, read from the result schema and the result files (never from ``benchmark``).

The checked-in schema (``schema/result.schema.json``, generated from the benchmark's metric declarations)
lists the declared metrics in table order, each pinned to its label, group, direction and unit, with its
display precision (``x-decimals``) and the column groups' titles.  A result file may carry further metrics
(an extension registered with ``benchmark.scoring.register_metric``); they are shown from their own label,
group, direction and unit, at :data:`DEFAULT_DECIMALS` places, after the last column of their group.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any, NamedTuple

from leaderboard.schema import result_schema

#: Places shown for a metric that the schema does not declare.
DEFAULT_DECIMALS = 3


@dataclass(frozen=True)
class Column:
    """One metric column of the table."""

    key: str
    label: str
    group: str
    direction: str
    unit: str
    decimals: int

    @property
    def arrow(self) -> str:
        """``↓`` when lower is better, ``↑`` when higher is better."""
        return "↑" if self.direction == "higher" else "↓"


class ColumnGroup(NamedTuple):
    """A run of adjacent columns of one group: its key, header text and number of columns."""

    key: str
    title: str
    span: int


def _pinned(entry: dict[str, Any]) -> dict[str, Any]:
    return {name: rule["const"] for part in entry["allOf"] for name, rule in part.get("properties", {}).items()}


@cache
def declared_columns() -> tuple[Column, ...]:
    """The schema's declared metrics, in table order, each group's together in the order of the groups (a metric
    declared later joins its group's columns: a table never shows one group twice)."""
    columns = []
    for key, entry in result_schema()["properties"]["metrics"]["properties"].items():
        pinned = _pinned(entry)
        columns.append(Column(key, pinned["label"], pinned["group"], pinned["direction"], pinned["unit"],
                              int(entry["x-decimals"])))
    order = list(group_titles())
    return tuple(sorted(columns, key=lambda c: order.index(c.group) if c.group in order else len(order)))


@cache
def group_titles() -> dict[str, str]:
    """Column-group key -> header text, in the schema's order."""
    return {g["const"]: g["title"] for g in result_schema()["$defs"]["metric"]["properties"]["group"]["oneOf"]}


@cache
def statistic_titles() -> dict[str, str]:
    """Statistic name (a key of a result's ``statistics.prediction``) -> header text, from the schema."""
    properties = result_schema()["$defs"]["statistics"]["properties"]
    return {name: rule.get("title", name) for name, rule in properties.items()}


def table_columns(metric_sets: Iterable[dict[str, Any]]) -> tuple[Column, ...]:
    """The declared columns plus every other metric key found in ``metric_sets`` (each a result's
    ``metrics`` object, in file order): the first object that has the key gives its label, group,
    direction and unit; it goes after the last column of its group."""
    columns = list(declared_columns())
    for metrics in metric_sets:
        for key, m in metrics.items():
            if any(c.key == key for c in columns):
                continue
            column = Column(key, m["label"], m["group"], m["direction"], m["unit"], DEFAULT_DECIMALS)
            same = [k for k, c in enumerate(columns) if c.group == column.group]
            columns.insert(same[-1] + 1 if same else len(columns), column)
    return tuple(columns)


def column_groups(columns: tuple[Column, ...]) -> tuple[ColumnGroup, ...]:
    """Adjacent columns of one group, in table order, titled from the schema (the key when it has none)."""
    titles, groups = group_titles(), []
    for column in columns:
        if groups and groups[-1].key == column.group:
            groups[-1] = groups[-1]._replace(span=groups[-1].span + 1)
        else:
            groups.append(ColumnGroup(column.group, titles.get(column.group, column.group), 1))
    return tuple(groups)
