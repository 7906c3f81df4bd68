import numpy as np
import pyarrow.parquet as pq
import pytest

from filters import METADATA_COLUMNS, STATISTICS_VERSION, StatisticsTable, clip_row, clip_statistics, filter_names
from filters.statistics import StatisticsFileError
from filters.synthetic import gesture_motion, standing_motion
from tests.filters.conftest import clip_of


def test_clip_statistics_is_a_flat_namespaced_row(robot, config):
    row = clip_statistics(clip_of(standing_motion(20, robot), robot), config)
    assert all(key.split(".")[0] in filter_names() for key in row)
    assert all(isinstance(v, int | float | str) for v in row.values())
    for key in config.statistic_parameters():                      # every parameter is recorded
        assert row[key] == config.statistic_parameters()[key]


def test_parquet_round_trip_keeps_values_config_and_robot(tmp_path, robot, config):
    rows = [clip_row(f"c{i}", str(i % 2 + 1), "train" if i % 2 else "val",
                     clip_of(gesture_motion(40 + i, seed=i, robot=robot), robot, 1.5 + i), config) for i in range(3)]
    table = StatisticsTable.from_rows(rows, config, robot.asset.sha256)
    assert len(table) == 3 and table.hours == pytest.approx(sum(r["motion_seconds"] for r in rows) / 3600)
    path = table.write_parquet(tmp_path / "stats.parquet")
    meta = pq.read_schema(path).metadata
    assert meta[b"beat2g1.robot.asset_sha256"].decode() == robot.asset.sha256
    assert meta[b"beat2g1.filters.config_sha256"].decode() == config.sha256
    back = StatisticsTable.read_parquet(path)
    assert back.config == config and back.asset_sha256 == robot.asset.sha256
    assert back.statistics_version == STATISTICS_VERSION
    for i, row in enumerate(rows):
        assert back.row(i) == row
    assert set(METADATA_COLUMNS) <= set(back.columns)
    assert back.column("self_collision.max_depth_m").dtype == np.float64


def test_bad_tables(tmp_path, robot, config):
    row = clip_row("a", "1", "train", clip_of(standing_motion(5, robot), robot), config)
    with pytest.raises(ValueError, match=r"rows\[1\] \(clip 'b'\): keys differ"):
        StatisticsTable.from_rows([row, {**{k: v for k, v in row.items() if k != "duration.audio_frames"},
                                         "clip_id": "b"}], config, robot.asset.sha256)
    import pyarrow as pa
    pq.write_table(pa.table({"x": [1]}), tmp_path / "plain.parquet")
    with pytest.raises(StatisticsFileError, match="schema metadata key"):
        StatisticsTable.read_parquet(tmp_path / "plain.parquet")
    with pytest.raises(StatisticsFileError, match="statistics table not found"):
        StatisticsTable.read_parquet(tmp_path / "none.parquet")
    (tmp_path / "text.parquet").write_text("not parquet")
    with pytest.raises(StatisticsFileError, match="cannot be read as Parquet"):
        StatisticsTable.read_parquet(tmp_path / "text.parquet")
    table = StatisticsTable.from_rows([row], config, robot.asset.sha256)
    with pytest.raises(KeyError, match="did you mean"):
        table.column("self_collision.max_depth")
