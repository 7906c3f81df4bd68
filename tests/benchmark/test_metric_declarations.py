"""Metric declarations: one per metric, and everything derives from them (scorer, schema, leaderboard, table)."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from benchmark.baselines.simple import write_ground_truth, write_mean_pose
from benchmark.scoring import (
    BENCHMARK_VERSION,
    METRIC_SET,
    Metric,
    PerClipPlot,
    ScoreConfig,
    WeightedMean,
    register_metric,
    results_table,
    score_to_file,
    unregister_metric,
)
from benchmark.scoring.schema import SCHEMA_PATH, main, result_schema, schema_text

from .test_scoring import WindowStatistics

FAST = ScoreConfig(bootstrap_resamples=50, fgd_subset_repeats=5)


def _root_height(clip) -> dict[str, float]:
    return {"root_height": float(clip.prediction.root_pos[:, 2].mean())}


#: A toy metric: the frame-weighted mean base height (m) of the prediction.
TOY = Metric(key="root_height", label="Root z", group="robot", direction="higher", unit="m", decimals=3,
             since=BENCHMARK_VERSION, description="frame-weighted mean base height (m)",
             aggregate=WeightedMean(value="root_height", weight="frames"), per_clip=_root_height)


@pytest.fixture
def toy():
    register_metric(TOY)
    try:
        yield TOY
    finally:
        unregister_metric(TOY.key)


def test_checked_in_schema_is_generated_from_the_declarations():
    text = SCHEMA_PATH.read_text(encoding="utf-8")
    assert schema_text(result_schema(json.loads(text))) == text, "run `python -m benchmark.scoring.schema`"
    assert main(["--check"]) == 0


def test_leaderboard_columns_are_the_declarations():
    from leaderboard.columns import column_groups, declared_columns

    groups = [g.key for g in METRIC_SET.groups]
    in_groups = sorted(METRIC_SET, key=lambda m: groups.index(m.group))  # table order, each group's together
    assert [(c.key, c.label, c.group, c.direction, c.unit, c.decimals) for c in declared_columns()] == [
        (m.key, m.label, m.group, m.direction, m.unit, m.decimals) for m in in_groups]
    assert [(g.key, g.title) for g in column_groups(declared_columns())] == [
        (g.key, g.title) for g in METRIC_SET.groups]
    units = {c.key: c.unit for c in declared_columns()}
    assert units["delta_div"] == units["mm"] == "m"  # L1 distances of positions in metres (was "" on the page)


def test_registry_refuses_bad_declarations(toy):
    with pytest.raises(ValueError, match="already registered"):
        register_metric(TOY)
    with pytest.raises(ValueError, match="group 'nope'"):
        register_metric(dataclasses.replace(TOY, key="other", group="nope"))
    with pytest.raises(ValueError, match="column 'root_height' is already declared by root_height"):
        register_metric(dataclasses.replace(TOY, key="other"))
    with pytest.raises(ValueError, match="column 'frames' is already declared by every run"):
        register_metric(dataclasses.replace(TOY, key="other", aggregate=WeightedMean(value="frames")))
    with pytest.raises(ValueError, match="key must match"):
        register_metric(dataclasses.replace(TOY, key="Bad-Key"))
    with pytest.raises(ValueError, match="per_clip must be given"):
        register_metric(dataclasses.replace(TOY, key="other", aggregate=WeightedMean(value="x"), per_clip=None))
    with pytest.raises(ValueError, match=f"since must be a benchmark version from 1 to the current "
                                         f"{BENCHMARK_VERSION}, got {BENCHMARK_VERSION + 1}.*BENCHMARK_VERSION raised"):
        register_metric(dataclasses.replace(TOY, key="other", aggregate=WeightedMean(value="x"),
                                            per_clip=lambda clip: {"x": 1.0}, since=BENCHMARK_VERSION + 1))
    with pytest.raises(ValueError, match="plot needs per-clip values"):
        register_metric(dataclasses.replace(METRIC_SET["fgd"], key="other", plot=PerClipPlot(title="t", axis="a")))
    with pytest.raises(KeyError, match="not registered"):
        unregister_metric("other")


def test_declarations_take_keywords_and_a_metric_states_its_version():
    with pytest.raises(TypeError):
        Metric("x", "X", "robot", "lower", "", 3, "a metric", WeightedMean(value="x"), 1)  # positional: refused
    with pytest.raises(TypeError, match="since"):
        Metric(key="x", label="X", group="robot", direction="lower", unit="", decimals=3, description="d",
               aggregate=WeightedMean(value="x"))
    from filters import Filter, Parameter, Rule

    for declaration in (Filter, Parameter, Rule):
        with pytest.raises(TypeError):
            declaration("x", 1.0)


def test_a_registered_metric_is_scored_validated_and_shown(toy, dataset, reference, tmp_path):
    """The toy metric, registered and nothing else: in the result file and its per-clip table, accepted by the
    checked-in schema, a column of the built leaderboard and of its downloads, and of the terminal table."""
    from rich.console import Console

    from leaderboard import build_site
    from leaderboard.schema import validate

    write_ground_truth(dataset, tmp_path / "gt")
    write_mean_pose(dataset, tmp_path / "mean")
    records = []
    for name in ("gt", "mean"):
        result = score_to_file(tmp_path / name, reference, WindowStatistics(), tmp_path / "results" / f"{name}.json",
                               FAST, previews=0, entry_id=name, kind="baseline")
        records.append(json.loads((tmp_path / "results" / f"{name}.json").read_text()))
        assert result.per_clip.column_names[-5:] == ["ba_frames", "jerk_pairs", "contact_intervals", "zmp_frames",
                                                     "limit_frames"]  # values before weights, as before
    gt = records[0]
    assert list(gt["metrics"]) == list(METRIC_SET.keys()) and list(gt["metrics"])[-1] == "root_height"
    entry = gt["metrics"]["root_height"]
    assert (entry["label"], entry["unit"], entry["group"], entry["direction"]) == ("Root z", "m", "robot", "higher")
    frames = np.array([c.num_frames for c in dataset.split("val")], dtype=float)
    heights = np.array([c.qpos[:, 2].mean() for c in dataset.split("val")])
    assert entry["value"] == pytest.approx((heights * frames).sum() / frames.sum(), rel=1e-6)
    assert entry["interval"][0] <= entry["value"] <= entry["interval"][1] and entry["n"] == frames.size
    table = pq.read_table(tmp_path / "results" / gt["per_clip"]["file"])
    assert "root_height" in table.column_names
    assert validate(gt) == [] and validate(records[1]) == []

    report = build_site(tmp_path / "results", tmp_path / "site")
    assert not report.skipped
    index = report.index.read_text(encoding="utf-8")
    assert 'data-key="root_height" data-dir="higher"' in index and "Root z" in index
    assert index.count('data-key="root_height"') == 1 + 2  # the header and one cell per row
    with (tmp_path / "site" / "results.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[0]["root_height"]) > 0.0 and "root_height_low" in rows[0]

    console = Console(width=400, record=True)
    console.print(results_table(records))
    assert "Root z ↑" in console.export_text()


def test_a_metric_whose_per_clip_returns_other_columns_is_named(dataset, reference, tmp_path):
    broken = dataclasses.replace(TOY, per_clip=lambda clip: {"height": 1.0})
    register_metric(broken)
    try:
        write_mean_pose(dataset, tmp_path / "mean")
        with pytest.raises(ValueError, match="metric 'root_height': per_clip returned columns"):
            score_to_file(tmp_path / "mean", reference, WindowStatistics(),
                          tmp_path / "r.json", FAST, previews=0)
    finally:
        unregister_metric(broken.key)


def test_metrics_of_a_later_version_are_required_from_that_version_on():
    """The physical-feasibility metrics (benchmark v2) are required of v2 files only: a stored v1 file (written by
    the code before them) still validates; the same file claiming v2 names what it lacks."""
    from leaderboard.schema import validate

    from ..leaderboard.conftest import STORED_V1

    since = {m.key: m.since for m in METRIC_SET}
    assert since["zmp_outside"] == since["over_limit"] == 2 and since["fgd"] == 1
    assert [g.title for g in METRIC_SET.groups][-1] == "Physical feasibility"
    paper = ["fgd", "delta_div", "mm", "delta_ba", "delta_jerk", "foot_error", "contact_sliding", "ms_per_frame",
             "peak_ram_delta_mb"]
    assert list(METRIC_SET.keys())[:9] == paper  # the paper's Table I columns, unchanged and first
    stored = json.loads(STORED_V1.read_text())
    assert stored["benchmark_version"] == 1 and validate(stored) == []
    claimed = {**stored, "benchmark_version": 2}
    fields = {p.field for p in validate(claimed)}
    assert {"metrics.zmp_outside", "metrics.over_limit", "statistics.prediction.zmp_outside",
            "statistics.reference.over_limit"} <= fields
    assert "benchmark_version" in {p.field for p in validate({**stored, "benchmark_version": BENCHMARK_VERSION + 1})}


def test_a_weighted_mean_records_a_reference_only_with_its_statistic():
    with pytest.raises(ValueError, match="give reference and statistic together"):
        WeightedMean(value="x", reference="ref_x")
    both = WeightedMean(value="x", weight="frames", reference="ref_x", statistic="x")
    assert both.value_columns() == ("x", "ref_x") and both.weight_columns() == ("frames",)


@contextlib.contextmanager
def leaderboard_schema(schema: dict):
    """The leaderboard reading ``schema`` instead of the checked-in file (what regenerating it would give)."""
    import leaderboard.columns
    import leaderboard.plots
    import leaderboard.schema

    cached = (leaderboard.schema._validator, leaderboard.columns.declared_columns, leaderboard.columns.group_titles,
              leaderboard.columns.statistic_titles, leaderboard.plots.declared_plots)
    modules = (leaderboard.schema, leaderboard.columns, leaderboard.plots)
    originals = [module.result_schema for module in modules]
    for module in modules:
        module.result_schema = lambda: schema
    for function in cached:
        function.cache_clear()
    leaderboard.plots._CACHE.clear()
    try:
        yield
    finally:
        for module, original in zip(modules, originals, strict=True):
            module.result_schema = original
        for function in cached:
            function.cache_clear()
        leaderboard.plots._CACHE.clear()


def test_a_metric_of_the_next_version_keeps_every_stored_result(dataset, reference, tmp_path, monkeypatch):
    """Adding a metric as the README says: declared with since = BENCHMARK_VERSION + 1, the version raised to it, the
    schema regenerated.  Every stored result of the earlier versions (v1 and v2, checked in) still validates and
    still appears on the built site, each in its own comparability group, beside a result of the new version that
    has the new column and its per-clip panel."""
    from leaderboard import build_site
    from leaderboard.schema import validate

    from ..leaderboard.conftest import STORED_V1, STORED_V2

    new = BENCHMARK_VERSION + 1
    monkeypatch.setattr(METRIC_SET, "version", new)
    metric = dataclasses.replace(TOY, since=new, plot=PerClipPlot(title="Base height per clip", axis="z ({unit})"))
    register_metric(metric)
    try:
        schema = result_schema(json.loads(SCHEMA_PATH.read_text(encoding="utf-8")))
        assert schema["properties"]["metrics"]["properties"]["root_height"]["x-plot"]["axis"] == "z (m)"
        results = tmp_path / "results"
        for stored in (STORED_V1, STORED_V2):
            (results / stored.parent.name).mkdir(parents=True)
            for path in (stored, stored.with_suffix(".clips.parquet")):
                (results / stored.parent.name / path.name).write_bytes(path.read_bytes())
        write_mean_pose(dataset, tmp_path / "mean")
        score_to_file(tmp_path / "mean", reference, WindowStatistics(), results / "next" / "mean-pose-next.json",
                      dataclasses.replace(FAST, version=new), previews=0, entry_id="mean-pose-next", kind="baseline")
        with leaderboard_schema(schema):
            records = {path.stem: json.loads(path.read_text()) for path in results.rglob("*.json")}
            assert {stem: (r["benchmark_version"], validate(r)) for stem, r in records.items()} == {
                "mean-pose-v1": (1, []), "mean-pose-v2": (2, []), "mean-pose-next": (new, [])}
            assert "root_height" in records["mean-pose-next"]["metrics"]
            assert "root_height" not in records["mean-pose-v2"]["metrics"]
            report = build_site(results, tmp_path / "site")
            pages = {page.stem: page.read_text(encoding="utf-8")
                     for page in (tmp_path / "site" / "entries").glob("*.html")}
    finally:
        unregister_metric(metric.key)
    assert not report.skipped and sorted(report.entries) == ["mean-pose-next", "mean-pose-v1", "mean-pose-v2"]
    assert sorted(group.split("-")[0] for group in report.groups) == ["v1", "v2", f"v{new}"]
    index = report.index.read_text(encoding="utf-8")
    assert all(f"v{version}" in index for version in (1, 2, new)) and "Root z" in index
    assert "Base height per clip" in pages["mean-pose-next"] and "Base height per clip" not in pages["mean-pose-v2"]
    assert "Diversity per clip" in pages["mean-pose-v2"]  # the declared panels, from the schema
