"""Per-clip plots of one result as inline SVG strings (matplotlib, Agg backend, no XML prolog).

Which panels there are comes from the result schema (each metric's ``x-plot``, generated from its declaration in
the benchmark): a metric declared with a plot gets its panel on every entry page whose per-clip file has its columns.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from leaderboard.schema import result_schema  # noqa: E402

PREDICTION, REFERENCE = "#2f6fb0", "#d1762b"
_METADATA = re.compile(r"<metadata>.*?</metadata>\s*", re.S)


@dataclass(frozen=True)
class PlotSpec:
    """One per-clip panel: the prediction column, the matched reference column (or None), axis label."""

    metric: str
    title: str
    column: str
    reference: str | None
    axis: str


@cache
def declared_plots() -> tuple[PlotSpec, ...]:
    """The panels drawn from the per-clip Parquet, keyed to the metric they explain, in table order: every metric of
    the result schema with an ``x-plot`` (generated from the benchmark's metric declarations)."""
    metrics = result_schema()["properties"]["metrics"]["properties"]
    return tuple(PlotSpec(key, entry["x-plot"]["title"], entry["x-plot"]["column"], entry["x-plot"]["reference"],
                          entry["x-plot"]["axis"]) for key, entry in metrics.items() if "x-plot" in entry)


@dataclass(frozen=True)
class Plot:
    """A rendered panel: the metric it belongs to, a title, the SVG markup, and how many clips it shows."""

    metric: str
    title: str
    svg: str
    clips: int


def _svg(figure: plt.Figure, salt: str) -> str:
    buffer = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": salt, "svg.fonttype": "none"}):
        figure.savefig(buffer, format="svg", metadata={"Date": None, "Creator": None})
    plt.close(figure)
    text = buffer.getvalue()
    start = text.find("<svg")
    if start < 0:
        raise RuntimeError("matplotlib wrote no <svg> element")
    return _METADATA.sub("", text[start:]).strip()


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


def strip_plot(spec: PlotSpec, prediction: np.ndarray, reference: np.ndarray | None, salt: str) -> str:
    """Per-clip values as dots (prediction above, reference below, a grey line joining each clip's pair)."""
    rows = 2 if reference is not None else 1
    height = 0.75 + 0.55 * rows
    figure, axes = plt.subplots(figsize=(5.6, height))
    figure.subplots_adjust(left=0.17, right=0.97, bottom=0.55 / height, top=1 - 0.12 / height)
    rng = np.random.default_rng(0)
    jitter = rng.uniform(-0.12, 0.12, prediction.size)
    y_pred = rows - 1
    if reference is not None:
        both = np.isfinite(prediction) & np.isfinite(reference)
        segments = np.stack([np.stack([prediction[both], y_pred + jitter[both]], axis=1),
                             np.stack([reference[both], jitter[both]], axis=1)], axis=1)
        axes.add_collection(LineCollection(segments, colors="#c9ced6", linewidths=0.6, zorder=1))
        ok = np.isfinite(reference)
        axes.scatter(reference[ok], jitter[ok], s=14, color=REFERENCE, zorder=2, label="reference")
        if ok.any():
            axes.plot([np.mean(reference[ok])] * 2, [-0.3, 0.3], color=REFERENCE, linewidth=2)
    ok = np.isfinite(prediction)
    axes.scatter(prediction[ok], y_pred + jitter[ok], s=14, color=PREDICTION, zorder=2, label="prediction")
    if ok.any():
        axes.plot([np.mean(prediction[ok])] * 2, [y_pred - 0.3, y_pred + 0.3], color=PREDICTION, linewidth=2)
    axes.set_yticks(range(rows), ["reference", "prediction"][2 - rows:])
    axes.set_ylim(-0.6, rows - 0.4)
    axes.set_xlabel(f"{spec.axis}   (dots: clips, bar: mean)", fontsize=8)
    axes.tick_params(labelsize=8)
    for side in ("top", "right", "left"):
        axes.spines[side].set_visible(False)
    axes.grid(axis="x", color="#eceef1", linewidth=0.6)
    axes.set_axisbelow(True)
    return _svg(figure, salt)


_CACHE: dict[str, tuple[Plot, ...]] = {}
_CACHE_SIZE = 256


def plots_for(parquet: Path, sha256: str) -> tuple[Plot, ...]:
    """:func:`per_clip_plots` of a per-clip file whose ``sha256`` was checked, cached by that content hash."""
    if sha256 not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[sha256] = tuple(per_clip_plots(parquet, salt="clips"))
    return _CACHE[sha256]


def per_clip_plots(parquet: Path, salt: str) -> list[Plot]:
    """Every panel of :func:`declared_plots` whose columns exist and hold at least one finite value.

    ``salt`` seeds the SVG element ids (each panel adds its metric key, so panels on one page never collide).
    """
    table = pq.read_table(parquet)
    names = set(table.column_names)
    plots = []
    for spec in declared_plots():
        if spec.column not in names or (spec.reference is not None and spec.reference not in names):
            continue
        prediction = np.asarray(table.column(spec.column).to_numpy(zero_copy_only=False), dtype=float)
        reference = (None if spec.reference is None else
                     np.asarray(table.column(spec.reference).to_numpy(zero_copy_only=False), dtype=float))
        clips = int(np.isfinite(prediction).sum())
        if clips == 0:
            continue
        svg = strip_plot(spec, prediction, reference, f"{salt}-{spec.metric}")
        plots.append(Plot(spec.metric, spec.title, svg, clips))
    return plots
