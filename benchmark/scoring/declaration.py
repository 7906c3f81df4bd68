"""A metric declaration and the registry of them: the one place a metric is described.

A :class:`Metric` (declared by keyword only) says what the metric is called and shown as (key, label, column
group, direction, unit, decimals, description), the benchmark version that introduced it (``since``), how one
clip's values are computed (:attr:`Metric.per_clip`) and how they aggregate with which interval
(:attr:`Metric.aggregate`, :mod:`benchmark.scoring.aggregation`), and the leaderboard's per-clip panel of it
(:attr:`Metric.plot`, a :class:`PerClipPlot`).  Everything else derives from the registered declarations, in
registration order: the scorer's per-clip table and metric objects, the result file, the result JSON Schema
(:mod:`benchmark.scoring.schema`: every metric's per-clip columns, unit and panel too), the terminal table and,
through the result files and the schema, the leaderboard's columns and per-clip panels.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from benchmark.scoring.aggregation import FRAMES, Aggregation, Measured, recorded_statistic
from benchmark.scoring.clip_scores import ClipInput

#: Metric keys: result-file keys, per-clip column prefixes, CSV headers and HTML attributes.
KEY = re.compile(r"[a-z][a-z0-9_]{0,63}")
DIRECTIONS = ("lower", "higher")
#: Per-clip columns of every run, which no metric may declare.
RESERVED_COLUMNS = frozenset({"clip_id", "take", "speaker", FRAMES})
#: Unit spellings of the declarations (plain ASCII, as in result files) -> how a plot writes them.
_SUPERSCRIPTS = {"^2": "²", "^3": "³", "^-1": "⁻¹", "^-2": "⁻²"}


def display_unit(unit: str) -> str:
    """``unit`` as a figure writes it: powers as superscripts (``m/s^3`` -> ``m/s³``)."""
    for ascii_power, superscript in _SUPERSCRIPTS.items():
        unit = unit.replace(ascii_power, superscript)
    return unit


@dataclass(frozen=True, kw_only=True)
class MetricGroup:
    """A column group of the table (``key`` in the result files, ``title`` above its columns)."""

    key: str
    title: str


@dataclass(frozen=True, kw_only=True)
class PerClipPlot:
    """The leaderboard's per-clip panel of a metric: its clips' values as dots, the prediction's (the aggregation's
    first value column) above the reference's (its second, when it has one).

    Attributes:
        title: the panel's title.
        axis: the x-axis label; ``{unit}`` in it is replaced by the metric's unit as a figure writes it
            (:func:`display_unit`), e.g. ``"jerk ({unit})"`` -> ``jerk (m/s³)``.
    """

    title: str
    axis: str

    def to_schema(self, metric: Metric) -> dict[str, Any]:
        """The panel as the result schema carries it (``x-plot``): title, prediction and reference columns, axis."""
        values = metric.aggregate.value_columns()
        return {"title": self.title, "column": values[0], "reference": values[1] if len(values) > 1 else None,
                "axis": self.axis.format(unit=display_unit(metric.unit))}


@dataclass(frozen=True, kw_only=True)
class Metric:
    """One metric, declared once, by keyword.

    Attributes:
        key: result-file key (``[a-z][a-z0-9_]*``).
        label: column header, e.g. ``ΔDiv``; ``group`` the column group's key.
        direction: ``"lower"`` or ``"higher"`` is better.
        unit: unit of the value (``""`` for a dimensionless value), e.g. ``m``, ``m/s^3``.
        decimals: places shown on the leaderboard (ties at this precision share a mark).
        description: one sentence: the definition, with units.
        aggregate: how per-clip values become the dataset value and its interval.
        per_clip: ``ClipInput -> {column: value}`` with the aggregation's value and weight columns (weights
            as integers; ``frames`` is given); None for dataset-level metrics.
        multi_sample: ``per_clip`` reads :meth:`ClipInput.samples` (several samples per input) instead of the
            primary sample only; such columns follow the others in the per-clip table.
        since: the benchmark version that introduced the metric (required, checked at registration: at most the
            registry's version).  Result files of older versions do not have it and still validate (the result
            schema requires it from this version on); a metric new to this toolkit is ``BENCHMARK_VERSION + 1``,
            with ``BENCHMARK_VERSION`` raised to it (``benchmark/scoring/metric_set.py``).
        plot: its per-clip panel on the leaderboard's entry pages, or None.
    """

    key: str
    label: str
    group: str
    direction: str
    unit: str
    decimals: int
    description: str
    aggregate: Aggregation
    since: int
    per_clip: Callable[[ClipInput], Mapping[str, float]] | None = None
    multi_sample: bool = False
    plot: PerClipPlot | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        """The per-clip columns ``per_clip`` returns (values, then weights other than ``frames``)."""
        weights = tuple(w for w in self.aggregate.weight_columns() if w != FRAMES)
        return self.aggregate.value_columns() + weights

    def clip_values(self, clip: ClipInput) -> dict[str, float]:
        """:attr:`per_clip` of ``clip``, checked to return exactly :attr:`columns`."""
        if self.per_clip is None:
            return {}
        values = dict(self.per_clip(clip))
        if set(values) != set(self.columns):
            raise ValueError(f"metric {self.key!r}: per_clip returned columns {sorted(values)}, its aggregation "
                             f"reads {sorted(self.columns)}; return exactly those")
        return values

    def entry(self, measured: Measured, version: int) -> dict[str, Any]:
        """The result file's object for this metric (value and interval only when finite)."""
        value = measured.value
        finite = value is not None and math.isfinite(float(value))
        interval = measured.interval if finite else None
        return {"label": self.label, "group": self.group, "direction": self.direction, "unit": self.unit,
                "value": float(value) if finite else None,
                "interval": [float(interval[0]), float(interval[1])] if interval else None,
                "interval_method": measured.interval_method if interval else None, "n": measured.n,
                "version": version, "parameters": dict(measured.parameters), "source": measured.source,
                "note": measured.note}


class MetricRegistry:
    """The registered metrics in table order, their column groups and the benchmark ``version`` they make up.

    :meth:`register` checks a declaration against the others (unique key and per-clip columns, known group,
    the per-clip function present exactly when the aggregation reads per-clip columns, ``since`` not after
    ``version``, a panel only of per-clip values).
    """

    def __init__(self, groups: tuple[MetricGroup, ...], version: int):
        self.groups = groups
        self.version = version
        self._metrics: dict[str, Metric] = {}

    def register(self, metric: Metric) -> Metric:
        """Add ``metric`` after the registered ones; returns it.

        Raises:
            ValueError: naming the metric and the field that is wrong, and how to fix it.
        """
        where = f"metric {metric.key!r}"
        if not KEY.fullmatch(metric.key):
            raise ValueError(f"{where}: key must match {KEY.pattern} (it becomes a JSON key and a CSV column)")
        if metric.key in self._metrics:
            raise ValueError(f"{where}: already registered; unregister it first or pick another key")
        if metric.group not in {g.key for g in self.groups}:
            raise ValueError(f"{where}: group {metric.group!r} is not one of "
                             f"{[g.key for g in self.groups]}")
        if metric.direction not in DIRECTIONS:
            raise ValueError(f"{where}: direction must be one of {DIRECTIONS}, got {metric.direction!r}")
        if not isinstance(metric.since, int) or not 1 <= metric.since <= self.version:
            raise ValueError(f"{where}: since must be a benchmark version from 1 to the current {self.version}, got "
                             f"{metric.since!r}; a metric new to the benchmark is since={self.version + 1} with "
                             f"BENCHMARK_VERSION raised to {self.version + 1} (benchmark/scoring/metric_set.py), so "
                             "that the result files of earlier versions, which lack it, still validate")
        if metric.decimals < 0:
            raise ValueError(f"{where}: decimals must be >= 0, got {metric.decimals}")
        if (metric.per_clip is None) != (not metric.columns):
            raise ValueError(f"{where}: per_clip must be given exactly when the aggregation reads per-clip "
                             f"columns (it reads {list(metric.columns)})")
        if metric.plot is not None and not metric.aggregate.value_columns():
            raise ValueError(f"{where}: plot needs per-clip values; a dataset-level metric has none, set plot=None")
        taken = {column: m.key for m in self._metrics.values() for column in m.columns}
        for column in metric.columns:
            if column in RESERVED_COLUMNS or column in taken:
                owner = taken.get(column, "every run")
                raise ValueError(f"{where}: per-clip column {column!r} is already declared by {owner}; rename it")
        statistics = {recorded_statistic(m.aggregate): m.key for m in self._metrics.values()}
        statistic = recorded_statistic(metric.aggregate)
        if statistic is not None and statistic in statistics:
            raise ValueError(f"{where}: statistic {statistic!r} is already declared by "
                             f"{statistics[statistic]!r}; rename it")
        self._metrics[metric.key] = metric
        return metric

    def unregister(self, key: str) -> Metric:
        """Remove and return the metric ``key`` (KeyError naming it when absent)."""
        if key not in self._metrics:
            raise KeyError(f"metric {key!r} is not registered (registered: {list(self._metrics)})")
        return self._metrics.pop(key)

    def __iter__(self) -> Iterator[Metric]:
        return iter(tuple(self._metrics.values()))

    def __len__(self) -> int:
        return len(self._metrics)

    def __getitem__(self, key: str) -> Metric:
        return self._metrics[key]

    def keys(self) -> tuple[str, ...]:
        """The registered keys in table order."""
        return tuple(self._metrics)

    def group(self, key: str) -> MetricGroup:
        """The column group ``key``."""
        return next(g for g in self.groups if g.key == key)
