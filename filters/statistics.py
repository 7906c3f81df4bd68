"""Per-clip statistics of every registered filter, and the table of many clips' statistics stored as Parquet.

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
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from beat2g1.errors import InputFileError
from beat2g1.motion import RobotMotion
from beat2g1.robot import G1
from filters import registry
from filters.clip import ClipKinematics
from filters.config import FilterConfig, config_from_dict

#: Format version of the statistics table (stored in its metadata).  What the statistics *are* is
#: identified by :func:`filters.registry.statistics_fingerprint`, which changes with the code itself.
STATISTICS_VERSION = 1
METADATA_COLUMNS = ("clip_id", "speaker", "split", "motion_seconds", "audio_seconds")


class StatisticsFileError(InputFileError):
    """A statistics table that cannot be read (missing, not Parquet, not written by
    :meth:`StatisticsTable.write_parquet`, or of a newer version)."""


_METADATA_TYPES = {"clip_id": str, "speaker": str, "split": str, "motion_seconds": float, "audio_seconds": float}

_META_KEYS = {
    "config": b"beat2g1.filters.config",
    "config_sha256": b"beat2g1.filters.config_sha256",
    "statistics_version": b"beat2g1.filters.statistics_version",
    "asset_sha256": b"beat2g1.robot.asset_sha256",
}


def clip_statistics(clip: ClipKinematics, config: FilterConfig) -> dict[str, float | int | str]:
    """Every registered filter's statistics of one clip, as one flat row (see the module docstring).

    Per filter, in registry order: its statistic parameters (``"<filter>.<key>"``, the values ``config``
    gives), then what its ``statistics(clip, section)`` returns.

    Raises:
        ValueError: a filter returned a column outside its ``"<filter>."`` namespace, or one of its
            parameter columns.
    """
    row: dict[str, float | int | str] = {}
    for declared in registry.registered():
        section = config.section(declared.name)
        row.update({f"{declared.name}.{p.key}": getattr(section, p.key) for p in declared.parameters})
        values = declared.statistics(clip, section)
        wrong = next((key for key in values if not key.startswith(f"{declared.name}.") or key in row), None)
        if wrong is not None:
            raise ValueError(f"{declared.module}: statistics() returned column {wrong!r}; a filter's columns are "
                             f"\"{declared.name}.<statistic>\", and its parameters are added for it")
        row.update(values)
    return row


def motion_statistics(motion: RobotMotion, audio_seconds: float, config: FilterConfig,
                      robot: G1 | None = None) -> dict[str, float | int | str]:
    """The per-clip statistics stage: forward kinematics once (:meth:`ClipKinematics.from_motion`), then
    :func:`clip_statistics`.  Used by ``beat2g1 filter`` (:mod:`filters.folder`) and ``beat2g1 build``."""
    return clip_statistics(ClipKinematics.from_motion(motion, audio_seconds, robot), config)


def clip_row(clip_id: str, speaker: str, split: str, clip: ClipKinematics,
             config: FilterConfig) -> dict[str, float | int | str]:
    """Metadata columns plus :func:`clip_statistics`: one row of a :class:`StatisticsTable`."""
    return metadata_row(clip_id, speaker, split, clip.motion.duration, clip.audio_seconds) | clip_statistics(
        clip, config)


def metadata_row(clip_id: str, speaker: str, split: str, motion_seconds: float,
                 audio_seconds: float) -> dict[str, float | int | str]:
    """The :data:`METADATA_COLUMNS` of one row."""
    return {"clip_id": str(clip_id), "speaker": str(speaker), "split": str(split),
            "motion_seconds": motion_seconds, "audio_seconds": audio_seconds}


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
            StatisticsFileError: no such file, not Parquet, no filter metadata (not a statistics table), or a newer
                statistics version than this code.
        """
        path = Path(path)
        if not path.is_file():
            raise StatisticsFileError(f"{path}: statistics table not found; pass the statistics.parquet written by "
                                      "`beat2g1 build` or `beat2g1 filter`")
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowException) as error:
            raise StatisticsFileError(f"{path}: cannot be read as Parquet ({error}); pass a statistics.parquet") \
                from error
        meta = table.schema.metadata or {}
        missing = [key for key, raw in _META_KEYS.items() if raw not in meta]
        if missing:
            raise StatisticsFileError(f"{path}: schema metadata key {_META_KEYS[missing[0]].decode()!r} missing; "
                                      "this file was not written by StatisticsTable.write_parquet")
        version = int(meta[_META_KEYS["statistics_version"]])
        if version > STATISTICS_VERSION:
            raise StatisticsFileError(f"{path}: statistics version {version} is newer than this code's "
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
