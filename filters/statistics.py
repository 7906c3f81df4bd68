"""Per-clip statistics of every filter, and the table of many clips' statistics stored as Parquet.

A statistics row is a flat ``dict`` of namespaced columns, ``"<filter>.<name>"`` (e.g.
``"self_collision.max_depth_m"``), with units in the names.  Besides the measured numbers it holds
the statistic parameters the numbers depend on (``"high_frequency.cutoff_hz"``, the contact
detector's thresholds, the collision geometry and pair policy), so a row is self-describing and
:func:`filters.decide.decide` can refuse a configuration the row was not computed with.

:class:`StatisticsTable` adds per-clip metadata columns (:data:`METADATA_COLUMNS`) and is written as
Parquet (zstd) with the configuration (JSON), its sha256, the statistics version and the robot
asset's sha256 in the schema metadata.
"""

from __future__ import annotations

import difflib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from filters import duration, foot_contact, high_frequency, joint_continuity, joint_limits, self_collision, smoothness
from filters.clip import ClipKinematics
from filters.config import FILTERS, FilterConfig, config_from_dict

#: Version of the statistic definitions; bump when any statistic's meaning changes.
STATISTICS_VERSION = 1
METADATA_COLUMNS = ("clip_id", "speaker", "split", "motion_seconds", "audio_seconds")
_METADATA_TYPES = {"clip_id": str, "speaker": str, "split": str, "motion_seconds": float, "audio_seconds": float}

#: ``filter name -> statistics(clip, config)``, in :data:`filters.config.FILTERS` order.
STATISTICS: dict[str, Callable[[ClipKinematics, FilterConfig], dict]] = {
    "self_collision": self_collision.statistics,
    "joint_limits": joint_limits.statistics,
    "joint_continuity": joint_continuity.statistics,
    "smoothness": smoothness.statistics,
    "high_frequency": high_frequency.statistics,
    "foot_contact": foot_contact.statistics,
    "duration": duration.statistics,
}
assert tuple(STATISTICS) == FILTERS

_META_KEYS = {
    "config": b"beat2g1.filters.config",
    "config_sha256": b"beat2g1.filters.config_sha256",
    "statistics_version": b"beat2g1.filters.statistics_version",
    "asset_sha256": b"beat2g1.robot.asset_sha256",
}


def clip_statistics(clip: ClipKinematics, config: FilterConfig) -> dict[str, float | int | str]:
    """Every filter's statistics of one clip, as one flat row (see the module docstring)."""
    row: dict[str, float | int | str] = {}
    for compute in STATISTICS.values():
        row.update(compute(clip, config))
    return row


def clip_row(clip_id: str, speaker: str, split: str, clip: ClipKinematics,
             config: FilterConfig) -> dict[str, float | int | str]:
    """Metadata columns plus :func:`clip_statistics`: one row of a :class:`StatisticsTable`."""
    meta = {"clip_id": str(clip_id), "speaker": str(speaker), "split": str(split),
            "motion_seconds": clip.motion.duration, "audio_seconds": clip.audio_seconds}
    return meta | clip_statistics(clip, config)


class StatisticsTable:
    """Statistics of many clips, column-wise, with the configuration and robot they were computed with.

    Args:
        columns: ``name -> (N,)`` array; must include :data:`METADATA_COLUMNS` (the rules' statistic
            columns are looked up when a table is decided, with an error naming a missing one).
        config: the configuration whose statistic parameters produced the columns.
        asset_sha256: sha256 of the robot MJCF.
        statistics_version: :data:`STATISTICS_VERSION` of the code that computed them.
    """

    def __init__(self, columns: Mapping[str, np.ndarray], config: FilterConfig, asset_sha256: str,
                 statistics_version: int = STATISTICS_VERSION):
        self.columns = {name: np.asarray(values) for name, values in columns.items()}
        self.config, self.asset_sha256, self.statistics_version = config, asset_sha256, int(statistics_version)
        lengths = {name: values.shape for name, values in self.columns.items()}
        sizes = {shape[0] if len(shape) == 1 else -1 for shape in lengths.values()}
        if len(sizes) != 1 or -1 in sizes:
            raise ValueError(f"columns: expected 1-D arrays of one common length, got shapes {lengths}")
        missing = [name for name in METADATA_COLUMNS if name not in self.columns]
        if missing:
            raise ValueError(f"columns: missing metadata column {missing[0]!r} (need {', '.join(METADATA_COLUMNS)})")

    @classmethod
    def from_rows(cls, rows: Sequence[Mapping[str, object]], config: FilterConfig,
                  asset_sha256: str) -> StatisticsTable:
        """Stack rows of :func:`clip_row` (all with the same keys) into a table."""
        if not rows:
            raise ValueError("rows: expected at least one statistics row")
        keys = list(rows[0])
        for i, row in enumerate(rows):
            if list(row) != keys:
                diff = sorted(set(keys) ^ set(row))
                raise ValueError(f"rows[{i}] (clip {row.get('clip_id')!r}): keys differ from rows[0]'s"
                                 f"{f' at {diff[0]!r}' if diff else ' (order)'}")
        columns = {}
        for key in keys:
            values = [row[key] for row in rows]
            kind = _METADATA_TYPES.get(key) or type(values[0])
            if kind is str:
                columns[key] = np.array([str(v) for v in values], dtype=object)
            elif kind is bool:
                columns[key] = np.array(values, dtype=bool)
            elif kind is int:
                columns[key] = np.array(values, dtype=np.int64)
            else:
                columns[key] = np.array(values, dtype=np.float64)
        return cls(columns, config, asset_sha256)

    def __len__(self) -> int:
        return int(next(iter(self.columns.values())).shape[0])

    @property
    def num_clips(self) -> int:
        return len(self)

    @property
    def hours(self) -> float:
        """Total motion length in hours."""
        return float(self.columns["motion_seconds"].sum() / 3600.0)

    def column(self, name: str) -> np.ndarray:
        """One column; ``KeyError`` names close matches for an unknown name."""
        try:
            return self.columns[name]
        except KeyError:
            close = difflib.get_close_matches(name, list(self.columns), n=3)
            raise KeyError(f"statistics table has no column {name!r}"
                           + (f"; did you mean {', '.join(close)}?" if close else "")) from None

    def row(self, index: int) -> dict[str, float | int | str]:
        """Row ``index`` as a dict of Python scalars (as :func:`clip_row` made it)."""
        return {name: values[index].item() if isinstance(values[index], np.generic) else values[index]
                for name, values in self.columns.items()}

    # ----------------------------------------------------------------------------------------------
    def write_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write the table (zstd) with configuration, versions and robot hash in the schema metadata."""
        path = Path(path)
        arrays = {}
        for name, values in self.columns.items():
            arrays[name] = pa.array(values.tolist(), type=pa.string()) if values.dtype == object else pa.array(values)
        table = pa.table(arrays)
        meta = {
            _META_KEYS["config"]: json.dumps(self.config.to_dict(), sort_keys=True).encode(),
            _META_KEYS["config_sha256"]: self.config.sha256.encode(),
            _META_KEYS["statistics_version"]: str(self.statistics_version).encode(),
            _META_KEYS["asset_sha256"]: self.asset_sha256.encode(),
        }
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path, compression="zstd")
        return path

    @classmethod
    def read_parquet(cls, path: str | os.PathLike[str]) -> StatisticsTable:
        """Read a table written by :meth:`write_parquet`.

        Raises:
            FileNotFoundError: no such file.
            ValueError: the file lacks the filter metadata (not a statistics table) or has a newer
                statistics version than this code.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: statistics table not found")
        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        missing = [key for key, raw in _META_KEYS.items() if raw not in meta]
        if missing:
            raise ValueError(f"{path}: schema metadata key {_META_KEYS[missing[0]].decode()!r} missing; "
                             "this file was not written by StatisticsTable.write_parquet")
        version = int(meta[_META_KEYS["statistics_version"]])
        if version > STATISTICS_VERSION:
            raise ValueError(f"{path}: statistics version {version} is newer than this code's "
                             f"{STATISTICS_VERSION}; upgrade beat2g1")
        config = config_from_dict(json.loads(meta[_META_KEYS["config"]]), source=f"{path} (schema metadata)")
        columns = {}
        for name in table.column_names:
            column = table.column(name)
            if pa.types.is_string(column.type) or pa.types.is_large_string(column.type):
                columns[name] = np.array(column.to_pylist(), dtype=object)
            else:
                columns[name] = column.to_numpy()
        return cls(columns, config, meta[_META_KEYS["asset_sha256"]].decode(), version)
