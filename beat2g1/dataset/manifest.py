"""``manifest.json``: what a dataset directory holds, how it was made, and how to check it.

The manifest records the dataset version, every stage config, the code version, the robot asset and body-model
sha256, the split, each shard's sha256 and row count, totals (clips, hours, per speaker, per split) and the
normalisation statistics of the training split (computed from the stored float32 frames, i.e. exactly what a
reader returns).  It is written with sorted keys and no time stamp, so equal builds give equal bytes.
:func:`verify` re-hashes the shards and reports every problem.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import soundfile

from beat2g1.atomic import atomic_path
from beat2g1.dataset.schema import SCHEMA_VERSION, DatasetError, matrix_rows
from beat2g1.dataset.shards import SHARD_PATTERN, ShardInfo, layout_problems
from beat2g1.hashing import file_sha256
from beat2g1.motion import FEATURE_NAMES, NUM_FEATURES, NormStats

MANIFEST_NAME = "manifest.json"
MANIFEST_VERSION = 1
TRAIN_SPLIT = "train"
_SECONDS_PER_HOUR = 3600.0


def writer_versions() -> dict[str, str]:
    """Versions of the libraries whose output bytes enter the shards (recorded in the manifest)."""
    return {"pyarrow": pa.__version__, "libsndfile": soundfile.__libsndfile_version__}


@dataclass(frozen=True)
class GroupTotals:
    """Clips and hours of one speaker or split."""

    clips: int
    hours: float

    def to_dict(self) -> dict:
        return {"clips": self.clips, "hours": self.hours}


@dataclass(frozen=True)
class Totals:
    """Dataset totals.

    Attributes:
        clips: rows over all shards.
        frames: motion frames over all clips.
        hours: motion duration over all clips, hours (sum of ``T / fps``).
        per_speaker, per_split: the same per speaker / per split name, sorted by name.
    """

    clips: int
    frames: int
    hours: float
    per_speaker: Mapping[str, GroupTotals]
    per_split: Mapping[str, GroupTotals]

    def to_dict(self) -> dict:
        return {"clips": self.clips, "frames": self.frames, "hours": self.hours,
                "per_speaker": {k: v.to_dict() for k, v in self.per_speaker.items()},
                "per_split": {k: v.to_dict() for k, v in self.per_split.items()}}

    @classmethod
    def from_dict(cls, data: dict) -> Totals:
        def groups(name: str) -> dict[str, GroupTotals]:
            return {k: GroupTotals(int(v["clips"]), float(v["hours"])) for k, v in sorted(data[name].items())}

        return cls(clips=int(data["clips"]), frames=int(data["frames"]), hours=float(data["hours"]),
                   per_speaker=groups("per_speaker"), per_split=groups("per_split"))


@dataclass(frozen=True, eq=False)
class Manifest:
    """The contents of ``manifest.json``.

    Attributes:
        dataset_version: version string of this dataset build (e.g. ``"1.0.0"``).
        code_version: version of the toolkit that built it (e.g. ``beat2g1.__version__`` or a git hash).
        robot_asset_sha256: sha256 of the G1 MJCF used.
        body_model_sha256: sha256 of the SMPL-X body model used (or of the stand-in).
        stage_configs: stage name -> that stage's config (JSON object).
        split: how clips were assigned to splits (JSON object, e.g. held-out speakers).
        shards: the shards in order.
        totals: clip and hour counts.
        norm_stats: statistics of the training split's frames, or None when it has no clips.
        schema_version: row layout version of the shards (:data:`SCHEMA_VERSION`).
        writers: library versions that determine the shard bytes (:func:`writer_versions`).
        stages: per cached stage, its identity (code fingerprint, the versions of the libraries under it and the
            sha256 of the asset files it reads: :meth:`beat2g1.pipeline.stages.Stage.identity`); the same
            identities are in the cache keys behind every row's ``provenance``.
        version: manifest format version.
    """

    dataset_version: str
    code_version: str
    robot_asset_sha256: str
    body_model_sha256: str
    stage_configs: Mapping
    split: Mapping
    shards: tuple[ShardInfo, ...]
    totals: Totals
    norm_stats: NormStats | None
    schema_version: int = SCHEMA_VERSION
    writers: Mapping = field(default_factory=writer_versions)
    stages: Mapping = field(default_factory=dict)
    version: int = MANIFEST_VERSION

    def __post_init__(self) -> None:
        object.__setattr__(self, "shards", tuple(self.shards))
        for name in ("stage_configs", "split", "writers", "stages"):
            try:
                value = json.loads(json.dumps(getattr(self, name), sort_keys=True, allow_nan=False))
            except (TypeError, ValueError) as error:
                raise ValueError(f"manifest: field {name!r} is not JSON-serialisable ({error})") from error
            if not isinstance(value, dict):
                raise ValueError(f"manifest: field {name!r} must be a JSON object, got {type(value).__name__}")
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict:
        return {
            "version": self.version, "dataset_version": self.dataset_version, "code_version": self.code_version,
            "robot_asset_sha256": self.robot_asset_sha256, "body_model_sha256": self.body_model_sha256,
            "stage_configs": self.stage_configs, "split": self.split, "schema_version": self.schema_version,
            "writers": self.writers, "stages": self.stages, "shards": [s.to_dict() for s in self.shards],
            "totals": self.totals.to_dict(),
            "norm_stats": None if self.norm_stats is None else self.norm_stats.to_dict(),
        }

    def to_json(self) -> str:
        """Deterministic JSON text: sorted keys, one-space indent, trailing newline."""
        return json.dumps(self.to_dict(), sort_keys=True, indent=1, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: dict, source: str = MANIFEST_NAME) -> Manifest:
        if not isinstance(data, dict) or data.get("version") != MANIFEST_VERSION:
            found = data.get("version") if isinstance(data, dict) else None
            raise DatasetError(f"{source}: field 'version' is {found!r}; this toolkit reads manifest version "
                               f"{MANIFEST_VERSION}; rebuild the dataset with this toolkit")
        if data.get("schema_version") != SCHEMA_VERSION:
            raise DatasetError(f"{source}: field 'schema_version' is {data.get('schema_version')!r}; this toolkit "
                               f"reads shards of schema version {SCHEMA_VERSION}; rebuild the dataset")
        try:
            shards = tuple(ShardInfo.from_dict(s, f"{source}: shards[{i}]") for i, s in enumerate(data["shards"]))
            stats = data["norm_stats"]
            return cls(
                dataset_version=str(data["dataset_version"]), code_version=str(data["code_version"]),
                robot_asset_sha256=str(data["robot_asset_sha256"]), body_model_sha256=str(data["body_model_sha256"]),
                stage_configs=data["stage_configs"], split=data["split"], shards=shards,
                totals=Totals.from_dict(data["totals"]),
                norm_stats=None if stats is None else NormStats.from_dict(stats, f"{source}: norm_stats"),
                schema_version=int(data["schema_version"]), writers=data["writers"], stages=data.get("stages", {}),
                version=int(data["version"]),
            )
        except (KeyError, TypeError, AttributeError) as error:
            raise DatasetError(f"{source}: missing or malformed field {error}; rebuild the manifest with "
                               "write_manifest") from error


def _read_columns(root: Path, shards: Sequence[ShardInfo], columns: list[str]) -> Iterator[tuple[str, pa.Table]]:
    for info in shards:
        path = root / info.name
        try:
            yield info.name, pq.read_table(path, columns=columns)
        except (OSError, pa.ArrowException) as error:
            raise DatasetError(f"{path}: cannot read shard ({error}); rebuild it") from error


def compute_totals(out_dir: str | os.PathLike[str], shards: Sequence[ShardInfo]) -> Totals:
    """Totals over the shards, read from their small columns (no motion or audio is decoded)."""
    clips, frames, seconds = 0, 0, 0.0
    per: dict[str, dict[str, list]] = {"speaker": {}, "split": {}}
    for _, table in _read_columns(Path(out_dir), shards, ["speaker", "split", "num_frames", "fps"]):
        columns = table.to_pydict()
        for speaker, split, count, fps in zip(columns["speaker"], columns["split"], columns["num_frames"],
                                              columns["fps"], strict=True):
            clips, frames, seconds = clips + 1, frames + count, seconds + count / fps
            for key, value in (("speaker", speaker), ("split", split)):
                entry = per[key].setdefault(value, [0, 0.0])
                entry[0] += 1
                entry[1] += count / fps

    def groups(key: str) -> dict[str, GroupTotals]:
        return {k: GroupTotals(n, s / _SECONDS_PER_HOUR) for k, (n, s) in sorted(per[key].items())}

    return Totals(clips=clips, frames=frames, hours=seconds / _SECONDS_PER_HOUR, per_speaker=groups("speaker"),
                  per_split=groups("split"))


def compute_norm_stats(out_dir: str | os.PathLike[str], shards: Sequence[ShardInfo],
                       split: str = TRAIN_SPLIT) -> NormStats | None:
    """:class:`NormStats` over the stored (float32) ``frames39`` of the clips of ``split``; None if it has none."""

    root, used = Path(out_dir), [0]

    def frames() -> Iterator[np.ndarray]:
        for info in shards:
            parquet = pq.ParquetFile(root / info.name)
            for group in range(parquet.num_row_groups):
                table = parquet.read_row_group(group, columns=["split", "frames39"]).combine_chunks()
                rows = matrix_rows(table.column("frames39").chunk(0), NUM_FEATURES, info.name, "frames39")
                for row_split, row in zip(table.column("split").to_pylist(), rows, strict=True):
                    if row_split == split:
                        used[0] += 1
                        yield row.astype(np.float64)

    stats = NormStats.from_clips(_until_empty(frames(), used), feature_names=FEATURE_NAMES)
    return stats if used[0] else None


def _until_empty(frames: Iterator[np.ndarray], used: list[int]) -> Iterator[np.ndarray]:
    """``frames``, then one dummy frame when there were none, so that ``NormStats.from_clips`` does not raise."""
    yield from frames
    if not used[0]:
        yield np.zeros((1, NUM_FEATURES))


def build_manifest(
    out_dir: str | os.PathLike[str],
    shards: Sequence[ShardInfo],
    *,
    dataset_version: str,
    code_version: str,
    robot_asset_sha256: str,
    body_model_sha256: str,
    stage_configs: Mapping,
    split: Mapping,
    stages: Mapping | None = None,
    train_split: str = TRAIN_SPLIT,
) -> Manifest:
    """The manifest of freshly written ``shards`` in ``out_dir``: totals and training statistics read back."""
    return Manifest(
        dataset_version=dataset_version, code_version=code_version, robot_asset_sha256=robot_asset_sha256,
        body_model_sha256=body_model_sha256, stage_configs=stage_configs, split=split, shards=tuple(shards),
        totals=compute_totals(out_dir, shards), norm_stats=compute_norm_stats(out_dir, shards, train_split),
        stages=stages or {},
    )


def write_manifest(out_dir: str | os.PathLike[str], manifest: Manifest) -> Path:
    """Write ``manifest.json`` into ``out_dir`` (atomically); returns its path."""
    path = Path(out_dir) / MANIFEST_NAME
    with atomic_path(path) as tmp:
        tmp.write_text(manifest.to_json())
    return path


def manifest_sha256(out_dir: str | os.PathLike[str]) -> str:
    """sha256 (hex) of a dataset's ``manifest.json``: names that exact dataset in encoders, checkpoints, results.

    Raises:
        DatasetError: ``out_dir`` holds no manifest (it is not a dataset folder).
    """
    path = Path(out_dir) / MANIFEST_NAME
    if not path.is_file():
        raise DatasetError(f"{path}: no dataset manifest; is {out_dir} a folder written by `beat2g1 build`?")
    return file_sha256(path)


def load_manifest(out_dir: str | os.PathLike[str]) -> Manifest:
    """Read ``manifest.json`` of a dataset directory.

    Raises:
        DatasetError: missing, unreadable or malformed manifest (the message names the file and field).
    """
    path = Path(out_dir) / MANIFEST_NAME
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise DatasetError(f"{path}: cannot read the dataset manifest ({error}); is {out_dir} a beat2g1 dataset "
                           "directory?") from error
    return Manifest.from_dict(data, str(path))


def verify(out_dir: str | os.PathLike[str]) -> list[str]:
    """Every problem of a dataset directory, one sentence each; an empty list when it is intact.

    Checks: the manifest loads; each listed shard exists, has the listed size, sha256 and row count and is
    readable Parquet; no unlisted ``shard-*.parquet`` lies beside them; the rows add up to ``totals.clips``; the
    shards have the layout :func:`~beat2g1.dataset.shards.write_shards` writes
    (:func:`~beat2g1.dataset.shards.layout_problems`: one split per shard; within a split, row groups of one size
    but its last, and every shard but its last at least the build's ``shard_bytes``, when the manifest records it).
    """
    root = Path(out_dir)
    try:
        manifest = load_manifest(root)
    except DatasetError as error:
        return [str(error)]
    problems = []
    listed = {info.name for info in manifest.shards}
    for info in manifest.shards:
        path = root / info.name
        if not path.is_file():
            problems.append(f"{info.name}: listed in the manifest but missing from {root}")
            continue
        size = path.stat().st_size
        if size != info.bytes:
            problems.append(f"{info.name}: {size} bytes, the manifest lists {info.bytes}")
        digest = file_sha256(path)
        if digest != info.sha256:
            problems.append(f"{info.name}: sha256 {digest} does not match the manifest's {info.sha256}; the file "
                            "is corrupt or was changed after the build: rebuild or re-download it")
        try:
            rows = pq.ParquetFile(path).metadata.num_rows
        except (OSError, pa.ArrowException) as error:
            problems.append(f"{info.name}: not readable as Parquet ({error})")
            continue
        if rows != info.rows:
            problems.append(f"{info.name}: {rows} rows, the manifest lists {info.rows}")
    if not problems:
        problems += layout_problems(root, manifest.shards, manifest.stage_configs.get("build", {}).get("shard_bytes"))
    for path in sorted(root.iterdir()):
        if SHARD_PATTERN.fullmatch(path.name) and path.name not in listed:
            problems.append(f"{path.name}: a shard file not listed in the manifest (left from another build?)")
    total_rows = sum(info.rows for info in manifest.shards)
    if total_rows != manifest.totals.clips:
        problems.append(f"{MANIFEST_NAME}: shards list {total_rows} rows but totals.clips is {manifest.totals.clips}")
    return problems
