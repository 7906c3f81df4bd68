"""The registry: a filter is one module, registered once; its statistics, rules, defaults and fingerprint follow."""

import importlib.util
import json
import math
import sys
import textwrap

import pyarrow.parquet as pq
import pytest

from filters import (
    ConfigError,
    Filter,
    Parameter,
    Rule,
    StatisticsTable,
    clip_statistics,
    config_from_dict,
    decide,
    decide_table,
    filter_names,
    load_config,
    register,
    statistics_fingerprint,
    unregister,
)
from filters.__main__ import main
from filters.ablate import apply_grid, parse_grid
from filters.registry import BUILTIN, fingerprinted_modules
from filters.synthetic import standing_motion, synthetic_statistics_table
from tests.filters.conftest import clip_of

TOY = '''
"""Toy filter: the number of frames, scaled by a parameter."""

from filters.registry import Filter, Parameter
from filters.rules import Rule


def statistics(clip, section):
    return {{"toy.scaled_frames": {body}}}


FILTER = Filter(
    name="toy",
    statistics=statistics,
    parameters=(Parameter(key="scale", default=2.0, unit="1", why="twice the frames"),),
    rules=(Rule(key="scaled_frames", default={threshold}, unit="frames", meaning="too many scaled frames",
                why="a toy bound"),),
)
'''


def toy_module(tmp_path, name: str, body: str = "section.scale * clip.num_frames", threshold: float = 50.0):
    """Write and import a toy filter module (a filter is one module); returns its ``FILTER``."""
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(TOY.format(body=body, threshold=threshold)))
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module.FILTER


@pytest.fixture
def toy(tmp_path):
    declared = register(toy_module(tmp_path, "toy_filter_v1"))
    yield declared
    unregister("toy")


def test_a_registered_filter_is_computed_decided_and_configured(toy, robot, tmp_path):
    assert filter_names() == (*BUILTIN, "toy")
    config = load_config()
    assert config.toy.scale == 2.0 and config.toy.scaled_frames == 50.0            # its defaults
    row = clip_statistics(clip_of(standing_motion(30, robot), robot), config)
    assert row["toy.scale"] == 2.0 and row["toy.scaled_frames"] == 60.0              # its statistic and parameter
    assert list(row)[-2:] == ["toy.scale", "toy.scaled_frames"]                      # after the built-ins
    decision = decide(row, config)
    assert decision.failed_filters == ("toy",) and decision.failures[0].rule == "toy.scaled_frames"
    path = tmp_path / "mine.toml"
    path.write_text("version = 1\n[toy]\nscaled_frames = 100\n")                      # a user's override
    assert decide(row, load_config(path)).keep
    path.write_text("version = 1\n[toy]\nscaled = 100\n")
    with pytest.raises(ConfigError, match=rf"{path}: unknown key toy\.scaled; \[toy\] has: scale, scaled_frames"):
        load_config(path)


def test_registration_is_checked(toy):
    with pytest.raises(ValueError, match="registered already"):
        register(toy)
    with pytest.raises(ValueError, match="built in"):
        unregister("duration")
    with pytest.raises(ValueError, match="declared twice"):
        Filter(name="twice", statistics=toy.statistics, parameters=(Parameter(key="a", default=1.0, unit="1",
               why="x"),), rules=(Rule(key="a", default=1.0, unit="1", meaning="y"),))


def test_a_statistic_outside_the_filter_namespace_is_refused(tmp_path, robot):
    register(toy_module(tmp_path, "toy_filter_bad", body="0.0, 'duration.motion_frames': 1"))
    try:
        with pytest.raises(ValueError, match=r"toy_filter_bad: statistics\(\) returned column 'duration"):
            clip_statistics(clip_of(standing_motion(5, robot), robot), load_config())
    finally:
        unregister("toy")


def test_fingerprint_follows_statistic_code_not_thresholds(tmp_path):
    builtin = statistics_fingerprint()
    assert builtin == statistics_fingerprint() and len(builtin) == 64
    fingerprints = {}
    for name, body, threshold in [("toy_fp_a", "section.scale * clip.num_frames", 50.0),
                                  ("toy_fp_b", "section.scale * clip.num_frames", 75.0),     # a threshold only
                                  ("toy_fp_c", "section.scale * clip.num_frames + 1.0", 50.0)]:  # the statistic
        register(toy_module(tmp_path, name, body, threshold))
        fingerprints[name] = statistics_fingerprint()
        unregister("toy")
    assert fingerprints["toy_fp_a"] != builtin                                        # a filter was registered
    assert fingerprints["toy_fp_a"] == fingerprints["toy_fp_b"]                       # rules are decided later
    assert fingerprints["toy_fp_c"] != fingerprints["toy_fp_a"]                       # its statistic code changed
    assert statistics_fingerprint() == builtin


def test_fingerprint_covers_the_core_code_a_statistic_uses():
    covered = set(fingerprinted_modules())
    assert {"filters.clip", "filters.statistics", "beat2g1.motion.contact", "beat2g1.motion.spectrum",
            "beat2g1.motion.jerk", "beat2g1.robot"} <= covered
    assert not covered & {"filters.decide", "filters.ablate", "filters.config", "filters.rules", "filters.registry"}


def old_table(tmp_path, absent: str = "foot_contact"):
    """A statistics.parquet written before filter ``absent`` existed: no columns, no configuration table."""
    table = synthetic_statistics_table(300, seed=7)
    columns = {k: v for k, v in table.columns.items() if not k.startswith(f"{absent}.")}
    path = StatisticsTable(columns, table.config, table.asset_sha256).write_parquet(tmp_path / "old.parquet")
    stored = pq.read_table(path)
    meta = dict(stored.schema.metadata)
    config = json.loads(meta[b"beat2g1.filters.config"])
    del config[absent]
    meta[b"beat2g1.filters.config"] = json.dumps(config, sort_keys=True).encode()
    pq.write_table(stored.replace_schema_metadata(meta), path)
    return path, table


def test_a_table_written_before_a_filter_existed_is_read_and_ablated(tmp_path, capsys):
    path, full = old_table(tmp_path)
    table = StatisticsTable.read_parquet(path)
    assert table.config == config_from_dict({"version": 1}, "defaults")              # absent table: defaults
    keep, failed = decide_table(table, table.config)
    assert not failed["foot_contact"].any()                                           # not evaluated: drops none
    expected = {name: mask for name, mask in decide_table(full, full.config)[1].items() if name != "foot_contact"}
    assert all((failed[name] == mask).all() for name, mask in expected.items())
    grid = parse_grid({"version": 1, "sweep": {"foot_contact.slide_mean_m_s": [0.1, math.inf],
                                               "smoothness.jerk_p99_m_s3": [100.0]}}, table.config)
    result = apply_grid(table, grid)
    assert result.not_evaluated == ("foot_contact.penetration_m", "foot_contact.longest_float_s",
                                    "foot_contact.slide_mean_m_s")
    grid_path = tmp_path / "grid.toml"
    grid_path.write_text('version = 1\n[sweep]\n"foot_contact.slide_mean_m_s" = [0.1, 0.2]\n')
    assert main(["ablate", "--stats", str(path), "--grid", str(grid_path), "--out", str(tmp_path / "out")]) == 0
    assert "not evaluated" in capsys.readouterr().out
    report = (tmp_path / "out" / "ablation.md").read_text()
    assert "- not evaluated (the statistics table has no column for them" in report and "`foot_contact" in report
