"""The published robot co-speech dataset: Parquet shards of kept clips plus ``manifest.json``.

Writing: build :class:`DatasetClip` rows, :func:`write_shards` them (zstd Parquet, sorted by clip id,
deterministic bytes), then :func:`build_manifest` and :func:`write_manifest`.  Checking: :func:`verify` lists
every missing or altered shard.  Reading: ``beat2g1.dataset.open(DIR)`` (:func:`open_dataset`) gives a
:class:`Dataset` with iteration, ``ds[clip_id]``, ``ds.split("train")``, ``ds.manifest`` and ``ds.norm_stats``;
:class:`TorchDataset` wraps a split for PyTorch.  The shards are plain Parquet for pandas/duckdb/``datasets``.
"""

from beat2g1.dataset.manifest import (
    MANIFEST_NAME,
    MANIFEST_VERSION,
    GroupTotals,
    Manifest,
    Totals,
    build_manifest,
    compute_norm_stats,
    compute_totals,
    load_manifest,
    manifest_sha256,
    verify,
    write_manifest,
    writer_versions,
)
from beat2g1.dataset.reader import Dataset, TorchDataset, open_dataset
from beat2g1.dataset.schema import (
    SCHEMA,
    SCHEMA_VERSION,
    DatasetClip,
    DatasetError,
    clips_from_batch,
    decode_flac,
    encode_flac,
    quantize_audio,
    to_record_batch,
)
from beat2g1.dataset.shards import DEFAULT_TARGET_BYTES, ROW_GROUP_ROWS, ShardInfo, write_shards

#: ``beat2g1.dataset.open(DIR)``, the name the issue asks for (shadows the builtin only inside this package).
open = open_dataset  # noqa: A001

__all__ = [
    "DEFAULT_TARGET_BYTES", "MANIFEST_NAME", "MANIFEST_VERSION", "ROW_GROUP_ROWS", "SCHEMA", "SCHEMA_VERSION",
    "Dataset", "DatasetClip", "DatasetError", "GroupTotals", "Manifest", "ShardInfo", "Totals", "TorchDataset",
    "build_manifest", "clips_from_batch", "compute_norm_stats", "compute_totals", "decode_flac", "encode_flac",
    "load_manifest", "manifest_sha256", "open", "open_dataset", "quantize_audio", "to_record_batch", "verify",
    "write_manifest", "write_shards", "writer_versions",
]
