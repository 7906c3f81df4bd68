"""Deterministic Parquet shards ``shard-00000.parquet``, ``shard-00001.parquet``, ... of :class:`DatasetClip` rows.

Rows are sorted by split, then by clip id, and a shard holds the clips of one split only, so each split is a set of
whole files (what a Hugging Face dataset card's ``data_files`` per split lists).  A shard is filled with row groups
of a fixed number of rows (:data:`ROW_GROUP_ROWS`) and closed after the row group that brings its size to
``target_bytes`` or more, or where the next split starts, so a shard overshoots the target by at most one row
group.  Every writer option that could change the bytes is set
explicitly (format version, data page version, zstd level, dictionary and statistics columns); Parquet stores
no time stamp, only the writer's ``created_by`` string (the pyarrow version, recorded in the manifest).  The
same clips and options therefore give byte-identical shards.  Each shard is written atomically.

Sized for readers: a row group (the unit a reader decodes for one clip) of 16 clips is about 5 MB uncompressed
for 10 s clips, 1-2 MB compressed; a shard of 256 MiB is a few hundred row groups, few enough files for a full
BEAT2 build (tens of shards) and small enough to download or memory-map one at a time.
:func:`layout_problems` checks a written dataset against this layout (``beat2g1 verify`` runs it).
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from beat2g1.atomic import atomic_path
from beat2g1.dataset.schema import DICTIONARY_COLUMNS, SCHEMA, DatasetClip, DatasetError, to_record_batch
from beat2g1.hashing import file_sha256

#: About 256 MiB per shard (the issue's "about 256 MB").
DEFAULT_TARGET_BYTES = 256 * 2**20
#: Rows per row group: the unit of random access (a read decodes one row group, ~5 MB for 10 s clips).
ROW_GROUP_ROWS = 16
ZSTD_LEVEL = 3
SHARD_NAME = "shard-{index:05d}.parquet"
SHARD_PATTERN = re.compile(r"shard-\d{5}\.parquet")

#: Parquet writer options, all explicit so that a change of pyarrow defaults cannot change the bytes silently.
PARQUET_OPTIONS: dict = {
    "version": "2.6",
    "data_page_version": "1.0",
    "compression": "zstd",
    "compression_level": ZSTD_LEVEL,
    "use_dictionary": list(DICTIONARY_COLUMNS),
    "write_statistics": ["clip_id", "speaker", "take", "emotion", "split", "start_frame", "end_frame", "fps",
                         "num_frames"],
    "use_byte_stream_split": False,
    "store_schema": True,
    "write_page_index": False,
    "write_page_checksum": False,
    "use_content_defined_chunking": False,
    "sorting_columns": [pq.SortingColumn(0)],
}


@dataclass(frozen=True)
class ShardInfo:
    """One written shard, as listed in the manifest (versioned with the manifest format).

    Attributes:
        name: file name inside the dataset directory, e.g. ``shard-00000.parquet``.
        sha256: hex sha256 of the file's bytes.
        rows: clips (rows) in the shard.
        bytes: file size in bytes.
    """

    name: str
    sha256: str
    rows: int
    bytes: int

    def to_dict(self) -> dict:
        return {"name": self.name, "sha256": self.sha256, "rows": self.rows, "bytes": self.bytes}

    @classmethod
    def from_dict(cls, data: dict, source: str = "shard entry") -> ShardInfo:
        try:
            info = cls(name=str(data["name"]), sha256=str(data["sha256"]), rows=int(data["rows"]),
                       bytes=int(data["bytes"]))
        except (KeyError, TypeError, ValueError) as error:
            raise DatasetError(f"{source}: missing or malformed field {error}; a shard entry needs 'name', 'sha256', "
                               "'rows' and 'bytes'") from error
        if not SHARD_PATTERN.fullmatch(info.name):
            raise DatasetError(f"{source}: field 'name' is {info.name!r}, expected shard-NNNNN.parquet")
        return info


def shard_order(clip: DatasetClip) -> tuple[str, str]:
    """The order of rows across the shards: by split, then by clip id."""
    return clip.split, clip.clip_id


def _ordered(clips: Iterable[DatasetClip], presorted: bool) -> Iterator[DatasetClip]:
    source = clips if presorted else sorted(clips, key=shard_order)
    previous, seen = None, set()
    for clip in source:
        if not isinstance(clip, DatasetClip):
            raise ValueError(f"write_shards: expected DatasetClip items, got {type(clip).__name__}")
        if clip.clip_id in seen:
            raise ValueError(f"write_shards: duplicate clip id: {clip.clip_id!r}; drop the duplicate")
        if previous is not None and shard_order(clip) < previous:
            raise ValueError(f"write_shards: clips out of (split, clip id) order: {shard_order(clip)!r} after "
                             f"{previous!r}; pass presorted=False, or sort them with shard_order")
        previous = shard_order(clip)
        seen.add(clip.clip_id)
        yield clip


class _Shard:
    """An open shard: an atomic temporary file with a Parquet writer on it."""

    def __init__(self, out_dir: Path, index: int, split: str) -> None:
        self.name, self.split = SHARD_NAME.format(index=index), split
        self.rows = 0
        self._stack = contextlib.ExitStack()
        self._tmp = self._stack.enter_context(atomic_path(out_dir / self.name))
        self._sink = self._stack.enter_context(pa.OSFile(str(self._tmp), "wb"))
        self._writer = pq.ParquetWriter(self._sink, SCHEMA, **PARQUET_OPTIONS)

    def write(self, clips: list[DatasetClip]) -> int:
        """Write one row group; returns the bytes written so far."""
        self._writer.write_batch(to_record_batch(clips), row_group_size=len(clips))
        self.rows += len(clips)
        return self._sink.tell()

    def close(self) -> ShardInfo:
        self._writer.close()
        self._sink.close()
        info = ShardInfo(self.name, file_sha256(self._tmp), self.rows, self._tmp.stat().st_size)
        self._stack.close()  # renames the temporary file into place
        return info

    def abort(self, error: BaseException) -> None:
        with contextlib.suppress(Exception):
            self._writer.close()
        self._stack.__exit__(type(error), error, error.__traceback__)


def write_shards(
    clips: Iterable[DatasetClip],
    out_dir: str | os.PathLike[str],
    target_bytes: int = DEFAULT_TARGET_BYTES,
    *,
    row_group_rows: int = ROW_GROUP_ROWS,
    presorted: bool = False,
) -> list[ShardInfo]:
    """Write ``clips`` as zstd Parquet shards into ``out_dir``, sorted by split and clip id, one split per shard;
    deterministic bytes.

    Args:
        clips: the kept clips; clip ids must be unique.
        out_dir: dataset directory (created); ``shard-*.parquet`` files of an earlier, larger build that are not
            rewritten are removed once every new shard is in place.
        target_bytes: a shard is closed once its file reaches this size (bytes); it overshoots by at most one
            row group.
        row_group_rows: rows per Parquet row group (part of the byte layout: keep it fixed between builds).
        presorted: ``clips`` already arrive in :func:`shard_order`; they are then streamed (one row group in
            memory) instead of being collected and sorted (all clips in memory).

    Returns:
        The shards in order (empty when there are no clips).

    Raises:
        ValueError: a bad ``target_bytes``/``row_group_rows``, a duplicate clip id, or (``presorted``) clips out
            of order.  No partially written shard is left behind.
    """
    if int(target_bytes) < 1 or int(row_group_rows) < 1:
        raise ValueError(f"write_shards: target_bytes and row_group_rows must be >= 1, got {target_bytes}, "
                         f"{row_group_rows}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    infos: list[ShardInfo] = []
    shard: _Shard | None = None
    pending: list[DatasetClip] = []
    try:
        for clip in _ordered(clips, presorted):
            if pending and pending[-1].split != clip.split:  # a split starts a new shard
                shard = shard or _Shard(out, len(infos), pending[-1].split)
                shard.write(pending)
                infos.append(shard.close())
                shard, pending = None, []
            elif shard is not None and not pending and shard.split != clip.split:
                infos.append(shard.close())
                shard = None
            pending.append(clip)
            if len(pending) < row_group_rows:
                continue
            shard = shard or _Shard(out, len(infos), clip.split)
            size = shard.write(pending)
            pending = []
            if size >= target_bytes:
                infos.append(shard.close())
                shard = None
        if pending:
            shard = shard or _Shard(out, len(infos), pending[-1].split)
            shard.write(pending)
        if shard is not None:
            infos.append(shard.close())
            shard = None
    except BaseException as error:
        if shard is not None:
            shard.abort(error)
        raise
    keep = {info.name for info in infos}
    for stale in out.iterdir():
        if SHARD_PATTERN.fullmatch(stale.name) and stale.name not in keep:
            stale.unlink()
    return infos


def shard_splits(path: str | os.PathLike[str]) -> list[str]:
    """The splits whose rows the shard at ``path`` holds, in row order (one for a shard :func:`write_shards`
    wrote)."""
    return pq.read_table(path, columns=["split"]).column("split").unique().to_pylist()


def layout_problems(out_dir: str | os.PathLike[str], shards: Iterable[ShardInfo],
                    target_bytes: int | None = None) -> list[str]:
    """How the shards depart from the layout :func:`write_shards` writes, one sentence each (empty: none).

    The rule: each shard holds one split; consecutive shards of one split are that split's run.  Within a run,
    every row group holds as many rows as the split's first (:data:`ROW_GROUP_ROWS` in a build) except the split's
    last, which may hold fewer; and, given ``target_bytes``, every shard but the split's last is at least
    ``target_bytes`` bytes (a shard is closed after the row group that brings it there, or where its split ends).
    """
    root, problems = Path(out_dir), []
    runs: list[tuple[str | None, list[ShardInfo]]] = []  # (split, its shards), in shard order
    for info in shards:
        splits = shard_splits(root / info.name)
        if len(splits) > 1:
            problems.append(f"{info.name}: holds rows of the splits {', '.join(splits)}, a shard holds one split: "
                            "rebuild it with write_shards")
        split = splits[0] if splits else None
        if runs and runs[-1][0] == split:
            runs[-1][1].append(info)
        else:
            runs.append((split, [info]))
    for split, run in runs:
        groups = [(info.name, k, metadata.row_group(k).num_rows) for info in run
                  for metadata in [pq.ParquetFile(root / info.name).metadata] for k in range(metadata.num_row_groups)]
        first = groups[0][2] if groups else 0
        for position, (name, k, rows) in enumerate(groups):
            if rows > first or (rows < first and position < len(groups) - 1):
                problems.append(f"{name}: row group {k} holds {rows} rows where split {split!r}'s first holds {first} "
                                "(only a split's last row group may hold fewer): rebuild it with write_shards")
        for info in run[:-1] if target_bytes else ():
            if info.bytes < target_bytes:
                problems.append(f"{info.name}: {info.bytes} bytes, below the shard target of {target_bytes} bytes "
                                f"although a later shard of split {split!r} follows: rebuild it with write_shards")
    return problems
