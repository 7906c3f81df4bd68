import csv
import math

import numpy as np
import pytest

from filters import ConfigError, decide_table, filter_names, load_grid, parse_grid
from filters.__main__ import main
from filters.ablate import apply_grid
from filters.synthetic import synthetic_statistics_table

GRID = """version = 1
[base]
"duration.frame_difference" = 1.0
[sweep]
"self_collision.max_depth_m" = [0.005, 0.02, inf]
"foot_contact.slide_mean_m_s" = [0.1, 0.2]
[[setting]]
name = "strict"
"high_frequency.energy_share" = 0.05
"smoothness.jerk_p99_m_s3" = 200.0
"""


@pytest.fixture(scope="module")
def table():
    return synthetic_statistics_table(600, seed=4)


def test_cli_writes_reports_whose_numbers_match_a_direct_count(tmp_path, table):
    stats = table.write_parquet(tmp_path / "stats.parquet")
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID)
    assert main(["ablate", "--stats", str(stats), "--grid", str(grid), "--out", str(tmp_path / "out")]) == 0
    for name in ("ablation.csv", "ablation.md", "ablation.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    with open(tmp_path / "out" / "ablation.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["setting"] for r in rows] == ["baseline", "self_collision.max_depth_m=0.005",
                                            "self_collision.max_depth_m=0.02", "self_collision.max_depth_m=inf",
                                            "foot_contact.slide_mean_m_s=0.1", "foot_contact.slide_mean_m_s=0.2",
                                            "strict"]
    overrides = [{}, {"self_collision.max_depth_m": 0.005}, {"self_collision.max_depth_m": 0.02},
                 {"self_collision.max_depth_m": math.inf}, {"foot_contact.slide_mean_m_s": 0.1},
                 {"foot_contact.slide_mean_m_s": 0.2},
                 {"high_frequency.energy_share": 0.05, "smoothness.jerk_p99_m_s3": 200.0}]
    hours = table.column("motion_seconds") / 3600
    val = table.column("split") == "val"
    speaker7 = table.column("speaker") == "7"
    for row, change in zip(rows, overrides, strict=True):
        config = table.config.with_thresholds({"duration.frame_difference": 1.0, **change})
        keep, failed = decide_table(table, config)
        assert int(row["kept_clips"]) == keep.sum()
        assert float(row["kept_hours"]) == pytest.approx(hours[keep].sum())
        assert int(row["kept_clips.split.val"]) == (keep & val).sum()
        assert float(row["kept_hours.speaker.7"]) == pytest.approx(hours[keep & speaker7].sum())
        several = np.sum([failed[f] for f in filter_names()], axis=0) >= 2
        assert int(row["dropped_by_several_clips"]) == several.sum()
        for f in filter_names():
            assert int(row[f"dropped_clips.{f}"]) == failed[f].sum()
            assert int(row[f"only_clips.{f}"]) == (failed[f] & ~several).sum()
    markdown = (tmp_path / "out" / "ablation.md").read_text()
    assert "| strict |" in markdown and "Filter overlap" in markdown


def test_overlap_counts_clips_dropped_by_both(table):
    result = apply_grid(table, parse_grid({"version": 1}, table.config))
    overlap = result.overlap(0)
    _, failed = decide_table(table, table.config)
    i, j = filter_names().index("foot_contact"), filter_names().index("joint_continuity")
    assert overlap[i, j] == (failed["foot_contact"] & failed["joint_continuity"]).sum()
    assert overlap[i, i] == failed["foot_contact"].sum()


@pytest.mark.parametrize(("text", "message"), [
    ('version = 1\n[sweep]\n"self_collision.depth" = [0.1]\n', r"unknown threshold 'self_collision\.depth'"),
    ('version = 1\n[sweep]\n"high_frequency.cutoff_hz" = [5.0]\n', "statistic parameter"),
    ('version = 1\n[base]\n"duration.frame_difference" = -1\n', r"\[base\]\.duration\.frame_difference"),
    ('version = 1\n[sweep]\n"duration.frame_difference" = 2\n', "non-empty list"),
    ('version = 1\n[[setting]]\n"duration.frame_difference" = 2\n', "key 'name'"),
    ('version = 1\n[swep]\n', "unknown table or key 'swep'"),
    ('[sweep]\n', "key 'version'"),
])
def test_bad_grids_name_the_file_and_key(tmp_path, table, text, message):
    path = tmp_path / "grid.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as error:
        load_grid(path, table.config)
    assert str(path) in str(error.value)


def test_cli_reports_bad_input(tmp_path, capsys, table):
    stats = table.write_parquet(tmp_path / "stats.parquet")
    (tmp_path / "grid.toml").write_text('version = 1\n[sweep]\n"x.y" = [1]\n')
    assert main(["ablate", "--stats", str(stats), "--grid", str(tmp_path / "grid.toml")]) == 2
    assert "unknown threshold 'x.y'" in capsys.readouterr().err


def test_example_grid_is_valid(table):
    from pathlib import Path

    import filters
    grid = load_grid(Path(filters.__file__).with_name("example_grid.toml"), table.config)
    assert len(grid.settings) > 20 and grid.settings[0].name == "baseline"
