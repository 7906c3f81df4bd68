"""Threshold ablations: apply a grid of thresholds to stored statistics, without recomputing anything.

Usage (mounted as ``beat2g1 ablate``, or ``python -m filters ablate``)::

    ablate --stats STATS.parquet --grid GRID.toml [--out DIR]

The statistics table (:class:`~filters.statistics.StatisticsTable`) carries the configuration it was
computed with; its thresholds are the *baseline* setting.  The grid changes thresholds only (a
statistic parameter such as ``high_frequency.cutoff_hz`` needs the statistics recomputed and is
refused).  Every setting is evaluated over all clips at once (a handful of vectorised comparisons
and ``bincount`` sums per setting; no per-clip Python loop): 20,000 clips x 30 settings take a few
milliseconds.

Grid TOML format (version 1; see ``filters/example_grid.toml``)::

    version = 1

    # Optional: thresholds changed in every setting, the baseline included ("<filter>.<key>" = value).
    [base]
    "duration.frame_difference" = 1.0

    # One-at-a-time sweeps: each value of each key is one setting; the other thresholds stay at base.
    [sweep]
    "self_collision.max_depth_m" = [0.005, 0.01, 0.02, 0.05, inf]
    "high_frequency.energy_share" = [0.1, 0.25, 0.5]

    # Optional explicit settings, each with a name and any number of threshold overrides.
    [[setting]]
    name = "strict"
    "self_collision.max_depth_m" = 0.01
    "foot_contact.slide_mean_m_s" = 0.1

Keys are rule names (``"<filter>.<threshold key>"``, quoted because of the dot); values are numbers
in the threshold's unit, ``inf`` disabling the rule.  Unknown keys and tables are errors that name the
file and the key.

Outputs in ``DIR`` (default: ``<STATS stem>_ablation`` beside the statistics file):

* ``ablation.csv``: one row per setting: the changed key and value, clips and hours kept (all, per
  split, per speaker), clips and hours dropped by each filter, clips dropped by that filter *only*,
  and clips dropped by several filters;
* ``ablation.md``: the same as Markdown tables, plus the filter-overlap matrix of the baseline
  (clips dropped by both filters of each pair);
* ``ablation.png``: kept hours vs threshold: an overview panel with one line per swept filter
  threshold, the threshold as a multiple of its baseline value (log axis), and one panel per swept
  threshold in its own unit (kept hours overall and per split).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from filters import registry
from filters.config import ConfigError, FilterConfig, read_toml
from filters.decide import config_rules, missing_rules
from filters.statistics import StatisticsTable

GRID_VERSION = 1


@dataclass(frozen=True)
class Setting:
    """One threshold setting: the baseline thresholds with ``overrides`` applied.

    Attributes:
        name: ``"baseline"``, ``"<key>=<value>"`` for a sweep point, or the explicit setting's name.
        overrides: ``"<filter>.<key>" -> value`` on top of the grid's base.
        key, value: the swept threshold and its value (``None`` for the baseline and explicit settings).
    """

    name: str
    overrides: dict[str, float] = field(default_factory=dict)
    key: str | None = None
    value: float | None = None


@dataclass(frozen=True)
class Grid:
    """A parsed grid file: base overrides and the settings to evaluate (baseline first)."""

    base: dict[str, float]
    settings: tuple[Setting, ...]
    source: str


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value) or value < 0:
        raise ConfigError(f"{where}: expected a threshold >= 0 (a number, or inf), got {value!r}")
    return float(value)


def _overrides(table: Mapping, known: Mapping[str, float], parameters: Mapping[str, object], where: str,
               skip: tuple[str, ...] = ()) -> dict[str, float]:
    out = {}
    for key, value in table.items():
        if key in skip:
            continue
        if key not in known:
            hint = ("it is a statistic parameter: recompute the statistics with a new configuration instead"
                    if key in parameters else f"thresholds are: {', '.join(known)}")
            raise ConfigError(f"{where}: unknown threshold {key!r}; {hint}")
        out[key] = _number(value, f"{where}.{key}")
    return out


def parse_grid(data: Mapping, config: FilterConfig, source: str = "<grid>") -> Grid:
    """Validate a parsed grid (module docstring) against ``config``'s thresholds.

    Raises:
        ConfigError: wrong version, unknown table, unknown or non-threshold key, or a bad value.
    """
    if data.get("version") != GRID_VERSION:
        raise ConfigError(f"{source}: key 'version': expected {GRID_VERSION}, got {data.get('version')!r}")
    unknown = sorted(set(data) - {"version", "base", "sweep", "setting"})
    if unknown:
        raise ConfigError(f"{source}: unknown table or key {unknown[0]!r}; a grid has version, [base], [sweep], "
                          "[[setting]]")
    known, parameters = config.thresholds(), config.statistic_parameters()
    if not isinstance(data.get("base", {}), Mapping):
        raise ConfigError(f"{source}: 'base' must be a table of \"<filter>.<key>\" = value")
    base = _overrides(data.get("base", {}), known, parameters, f"{source}: [base]")
    settings = [Setting("baseline")]
    sweep = data.get("sweep", {})
    if not isinstance(sweep, Mapping):
        raise ConfigError(f"{source}: 'sweep' must be a table of \"<filter>.<key>\" = [values]")
    for key, values in sweep.items():
        where = f"{source}: [sweep].{key}"
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: expected a non-empty list of thresholds, got {values!r}")
        _overrides({key: 0.0}, known, parameters, f"{source}: [sweep]")
        for value in values:
            number = _number(value, where)
            settings.append(Setting(f"{key}={number:g}", {key: number}, key, number))
    explicit = data.get("setting", [])
    if not isinstance(explicit, list):
        raise ConfigError(f"{source}: 'setting' must be an array of tables ([[setting]])")
    for i, entry in enumerate(explicit):
        where = f"{source}: [[setting]] #{i + 1}"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{where}: each [[setting]] must be a table with a name and threshold overrides")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{where}: key 'name': expected a non-empty string, got {name!r}")
        settings.append(Setting(name, _overrides(entry, known, parameters, where, skip=("name",))))
    return Grid(base=base, settings=tuple(settings), source=source)


def load_grid(path: str | os.PathLike[str], config: FilterConfig) -> Grid:
    """Read and validate a grid TOML file (see :func:`parse_grid`)."""
    data = read_toml(path, "grid file not found; see filters/example_grid.toml")
    return parse_grid(data, config, str(path))


@dataclass(frozen=True)
class AblationResult:
    """Every setting's outcome over all clips.

    Attributes:
        settings: as in the grid, baseline first.
        thresholds: ``(S,)`` dicts of all thresholds applied per setting.
        keep: ``(S, N)`` clip kept.
        failed: ``(S, F, N)`` clip failed any rule of filter ``filters[f]``.
        hours: ``(N,)`` motion hours of each clip.
        splits, speakers: sorted unique values; ``split_code``/``speaker_code`` ``(N,)`` index them.
        seconds: time spent evaluating the settings (excluding reading and writing files).
        filters: the filters, in configuration order.
        not_evaluated: rules whose statistic the table lacks (written before they existed): they drop
            no clip in any setting, and the reports name them.
    """

    settings: tuple[Setting, ...]
    thresholds: tuple[dict[str, float], ...]
    keep: np.ndarray
    failed: np.ndarray
    hours: np.ndarray
    splits: tuple[str, ...]
    split_code: np.ndarray
    speakers: tuple[str, ...]
    speaker_code: np.ndarray
    seconds: float
    filters: tuple[str, ...] = ()
    not_evaluated: tuple[str, ...] = ()

    def rows(self) -> list[dict[str, object]]:
        """One flat dict per setting (the CSV rows)."""
        out = []
        several = self.failed.sum(axis=1) >= 2                                  # (S, N)
        for s, setting in enumerate(self.settings):
            keep = self.keep[s]
            row: dict[str, object] = {
                "setting": setting.name, "key": setting.key or "",
                "value": "" if setting.value is None else setting.value,
                "clips": int(keep.size), "kept_clips": int(keep.sum()),
                "kept_hours": float(self.hours[keep].sum()),
            }
            split_clips = np.bincount(self.split_code, weights=keep, minlength=len(self.splits))
            split_hours = np.bincount(self.split_code, weights=self.hours * keep, minlength=len(self.splits))
            for i, split in enumerate(self.splits):
                row[f"kept_clips.split.{split}"] = int(split_clips[i])
                row[f"kept_hours.split.{split}"] = float(split_hours[i])
            for f, name in enumerate(self.filters):
                failed = self.failed[s, f]
                row[f"dropped_clips.{name}"] = int(failed.sum())
                row[f"dropped_hours.{name}"] = float(self.hours[failed].sum())
                row[f"only_clips.{name}"] = int((failed & ~several[s]).sum())
            row["dropped_by_several_clips"] = int(several[s].sum())
            speaker_hours = np.bincount(self.speaker_code, weights=self.hours * keep, minlength=len(self.speakers))
            speaker_clips = np.bincount(self.speaker_code, weights=keep, minlength=len(self.speakers))
            for i, speaker in enumerate(self.speakers):
                row[f"kept_clips.speaker.{speaker}"] = int(speaker_clips[i])
                row[f"kept_hours.speaker.{speaker}"] = float(speaker_hours[i])
            out.append(row)
        return out

    def overlap(self, setting: int = 0) -> np.ndarray:
        """``(F, F)`` clips dropped by both filters ``i`` and ``j`` (diagonal: by ``i``) under one setting."""
        failed = self.failed[setting].astype(np.int64)
        return failed @ failed.T


def apply_grid(table: StatisticsTable, grid: Grid) -> AblationResult:
    """Evaluate every setting of ``grid`` on ``table`` (vectorised over clips; see the module docstring)."""
    start = time.perf_counter()
    baseline = table.config
    names, rules, missing = baseline.filter_names, config_rules(baseline), missing_rules(table, baseline)
    values = {rule.name: table.column(rule.column).astype(np.float64, copy=False)
              for rule in rules if rule.name not in missing}
    never = np.zeros(len(table), dtype=bool)
    cache: dict[tuple[str, float], np.ndarray] = {}
    base = baseline.thresholds() | grid.base
    keep = np.empty((len(grid.settings), len(table)), dtype=bool)
    failed = np.empty((len(grid.settings), len(names), len(table)), dtype=bool)
    applied = []
    for s, setting in enumerate(grid.settings):
        thresholds = base | setting.overrides
        applied.append(thresholds)
        for f, name in enumerate(names):
            masks = [never]
            for rule in rules:
                if rule.filter != name or rule.name in missing:
                    continue
                key = (rule.name, thresholds[rule.name])
                if key not in cache:
                    cache[key] = rule.fails(values[rule.name], key[1])
                masks.append(cache[key])
            np.logical_or.reduce(masks, out=failed[s, f])
        np.logical_not(failed[s].any(axis=0), out=keep[s])
    splits, split_code = np.unique(table.column("split").astype(str), return_inverse=True)
    speakers, speaker_code = np.unique(table.column("speaker").astype(str), return_inverse=True)
    return AblationResult(
        settings=grid.settings, thresholds=tuple(applied), keep=keep, failed=failed,
        hours=table.column("motion_seconds").astype(np.float64) / 3600.0,
        splits=tuple(splits.tolist()), split_code=split_code, speakers=tuple(speakers.tolist()),
        speaker_code=speaker_code, seconds=time.perf_counter() - start, filters=names, not_evaluated=missing,
    )


# --------------------------------------------------------------------------------------------------
# Reports
def write_csv(result: AblationResult, path: Path) -> Path:
    rows = result.rows()
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def _md_table(header: list[str], body: list[list[object]]) -> list[str]:
    def cell(value: object) -> str:
        return f"{value:.3f}" if isinstance(value, float) else str(value)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(cell(v) for v in row) + " |" for row in body]


def write_markdown(result: AblationResult, path: Path, table: StatisticsTable, grid: Grid, stats_path: str) -> Path:
    rows = result.rows()
    lines = [
        "# Filter threshold ablation", "",
        f"- statistics: `{stats_path}` ({len(table)} clips, {table.hours:.3f} h; statistics version "
        f"{table.statistics_version}; robot asset sha256 `{table.asset_sha256[:16]}`)",
        f"- baseline configuration: `{table.config.source}` (sha256 `{table.config.sha256[:16]}`)",
        f"- grid: `{grid.source}`, {len(result.settings)} settings; evaluated in {result.seconds * 1e3:.1f} ms",
        "- a clip is dropped when any rule of any filter fails (statistic > threshold); "
        "`only` counts clips dropped by that filter alone, `several` clips dropped by two or more filters",
    ]
    if result.not_evaluated:
        lines.append(f"- not evaluated (the statistics table has no column for them: it was written before they "
                     f"existed; they drop no clip): {', '.join(f'`{name}`' for name in result.not_evaluated)}")
    lines += [
        "",
        "## Kept clips and hours per setting", "",
    ]
    header = ["setting", "kept clips", "kept h", *(f"{s} h" for s in result.splits),
              *(f"drop {f}" for f in result.filters), "several"]
    body = [[r["setting"], r["kept_clips"], r["kept_hours"], *(r[f"kept_hours.split.{s}"] for s in result.splits),
             *(f"{r[f'dropped_clips.{f}']} ({r[f'only_clips.{f}']} only)" for f in result.filters),
             r["dropped_by_several_clips"]] for r in rows]
    lines += _md_table(header, body)
    lines += ["", "## Kept hours per speaker", ""]
    lines += _md_table(["setting", *result.speakers],
                       [[r["setting"], *(r[f"kept_hours.speaker.{s}"] for s in result.speakers)] for r in rows])
    lines += ["", "## Filter overlap at the baseline (clips dropped by both)", ""]
    overlap = result.overlap(0)
    lines += _md_table(["", *result.filters], [[name, *overlap[i].tolist()] for i, name in enumerate(result.filters)])
    path.write_text("\n".join(lines) + "\n")
    return path


def write_plot(result: AblationResult, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    swept = list(dict.fromkeys(s.key for s in result.settings if s.key is not None))
    hours = result.hours @ result.keep.T                                        # (S,)
    columns = 1 + len(swept)
    width = min(columns, 3)
    rows = math.ceil(columns / width)
    figure, axes = plt.subplots(rows, width, figsize=(5.0 * width, 3.6 * rows), squeeze=False)
    overview = axes[0, 0]
    baseline = result.thresholds[0]
    for key in swept:
        points = [(s.value, hours[i]) for i, s in enumerate(result.settings) if s.key == key]
        finite = [v for v, _ in points if math.isfinite(v) and v > 0]
        scale = baseline[key] if math.isfinite(baseline[key]) and baseline[key] > 0 else max(finite, default=1.0)
        xy = sorted((v / scale, h) for v, h in points if math.isfinite(v) and v > 0)
        if xy:
            overview.plot(*zip(*xy, strict=True), marker="o", label=key)
    overview.axhline(hours[0], color="grey", linestyle=":", label="baseline")
    overview.set_xscale("log")
    overview.set_xlabel("threshold / baseline threshold")
    overview.set_ylabel("kept hours")
    overview.set_title("kept hours vs threshold (one line per filter threshold)", fontsize=9)
    overview.legend(fontsize=6)
    for n, key in enumerate(swept, start=1):
        ax = axes[n // width, n % width]
        index = [i for i, s in enumerate(result.settings) if s.key == key and math.isfinite(s.value)]
        index.sort(key=lambda i: result.settings[i].value)
        x = [result.settings[i].value for i in index]
        ax.plot(x, hours[index], marker="o", color="black", label="all splits")
        for c, split in enumerate(result.splits):
            weights = result.hours * (result.split_code == c)
            ax.plot(x, (weights @ result.keep.T)[index], marker=".", linewidth=0.8, label=split)
        off = [i for i, s in enumerate(result.settings) if s.key == key and not math.isfinite(s.value)]
        if off:
            ax.axhline(hours[off[0]], color="grey", linestyle="--", linewidth=0.8, label="rule off (inf)")
        unit = next(rule.unit for rule in registry.all_rules() if rule.name == key)
        ax.set_xlabel(f"{key} ({unit})")
        ax.set_ylabel("kept hours")
        ax.set_title(key, fontsize=9)
        ax.legend(fontsize=6)
    for n in range(columns, rows * width):
        axes[n // width, n % width].axis("off")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def write_reports(result: AblationResult, out: str | os.PathLike[str], table: StatisticsTable, grid: Grid,
                  stats_path: str = "") -> dict[str, Path]:
    """Write ``ablation.csv``, ``ablation.md`` and ``ablation.png`` into ``out``; return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return {"csv": write_csv(result, out / "ablation.csv"),
            "markdown": write_markdown(result, out / "ablation.md", table, grid, stats_path),
            "plot": write_plot(result, out / "ablation.png")}


# --------------------------------------------------------------------------------------------------
# Command line
def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``--stats STATS --grid GRID.toml [--out DIR]`` (the ``ablate`` command: :data:`filters.cli.ABLATE`)."""
    parser.add_argument("--stats", required=True, metavar="STATS", help="statistics table (Parquet)")
    parser.add_argument("--grid", required=True, metavar="GRID.toml", help="threshold grid (filters/example_grid.toml)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default: <STATS stem>_ablation beside STATS)")
    return parser


def run(args: argparse.Namespace) -> int:
    """Run an ablation from parsed arguments and print a summary.

    Raises:
        StatisticsFileError, ConfigError: an unreadable statistics table or a bad grid (the command line prints
            them and exits 2).
    """
    table = StatisticsTable.read_parquet(args.stats)
    grid = load_grid(args.grid, table.config)
    result = apply_grid(table, grid)
    stats = Path(args.stats)
    out = Path(args.out) if args.out else stats.with_name(f"{stats.stem}_ablation")
    paths = write_reports(result, out, table, grid, str(stats))
    print(f"{len(table)} clips, {table.hours:.2f} h; {len(result.settings)} settings evaluated in "
          f"{result.seconds * 1e3:.1f} ms")
    if result.not_evaluated:
        print(f"not evaluated (no such column in {stats}: written before these rules existed): "
              + ", ".join(result.not_evaluated))
    for row in result.rows():
        print(f"  {row['setting']:40s} kept {row['kept_clips']:6d} clips {row['kept_hours']:8.2f} h")
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0
