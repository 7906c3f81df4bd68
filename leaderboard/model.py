"""Typed, read-only view of one result file (format version 1); the columns are :mod:`leaderboard.columns`."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Entry kinds that are ranked; ``reference`` (ground truth) is listed but never ranked.
RANKED_KINDS = frozenset({"submission", "baseline"})


@dataclass(frozen=True)
class Metric:
    """One metric of a result, as stored."""

    key: str
    label: str
    group: str
    direction: str
    unit: str
    value: float | None
    interval: tuple[float, float] | None
    interval_method: str | None
    n: int | None
    version: int
    parameters: dict[str, Any]
    source: str
    note: str | None


@dataclass(frozen=True)
class Preview:
    """A preview that passed the path and content checks: an animated WebP or an MP4 video (``path``, the file on
    disk), its poster image (videos; None when absent) and the duration it shows (``frames`` at ``fps``; None for
    files of older results)."""

    clip_id: str
    path: Path
    caption: str
    poster: Path | None = None
    frames: int | None = None
    fps: float | None = None

    @property
    def is_video(self) -> bool:
        return self.path.suffix == ".mp4"


@dataclass(frozen=True)
class GroupKey:
    """What makes two results comparable: metric-set version, FGD encoder, and the exact dataset split."""

    benchmark_version: int
    encoder_sha256: str
    manifest_sha256: str
    split: str
    clip_ids_sha256: str

    @property
    def slug(self) -> str:
        """A short id, unique per key and safe for HTML ids: version, encoder prefix, hash of the whole key."""
        whole = "\n".join([str(self.benchmark_version), self.encoder_sha256, self.manifest_sha256, self.split,
                            self.clip_ids_sha256])
        return (f"v{self.benchmark_version}-enc-{self.encoder_sha256[:12]}-"
                f"{hashlib.sha256(whole.encode('utf-8')).hexdigest()[:10]}")


@dataclass(frozen=True)
class Result:
    """One result file that passed the schema and the safety checks."""

    source: Path
    raw: dict[str, Any]
    metrics: dict[str, Metric]
    previews: tuple[Preview, ...]
    per_clip: Path | None
    warnings: tuple[str, ...] = field(default=())

    @property
    def entry(self) -> dict[str, Any]:
        """The ``entry`` block (id, kind, method, authors, ...)."""
        return self.raw["entry"]

    @property
    def id(self) -> str:
        """The validated entry id."""
        return self.raw["entry"]["id"]

    @property
    def kind(self) -> str:
        """``submission``, ``baseline`` or ``reference``."""
        return self.raw["entry"]["kind"]

    @property
    def complete(self) -> bool:
        """Whether every clip of the split was scored."""
        return bool(self.raw["coverage"]["complete"])

    @property
    def ranked(self) -> bool:
        """Ranked rows: baselines and submissions that scored the whole split."""
        return self.kind in RANKED_KINDS and self.complete

    @property
    def group_key(self) -> GroupKey:
        """The comparability key of this result."""
        d = self.raw["dataset"]
        return GroupKey(self.raw["benchmark_version"], self.raw["encoder"]["sha256"], d["manifest_sha256"],
                        d["split"], d["clip_ids_sha256"])
