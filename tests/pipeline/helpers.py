"""Helpers shared by the pipeline tests."""

import hashlib
from pathlib import Path


def digests(out: Path) -> dict[str, str]:
    """sha256 of a dataset folder's manifest, statistics table and shards, by file name."""
    names = ["manifest.json", "statistics.parquet", *sorted(p.name for p in out.glob("shard-*.parquet"))]
    return {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in names}
