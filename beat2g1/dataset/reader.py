"""Reading a dataset directory: :func:`open_dataset` and the PyTorch wrapper :class:`TorchDataset`.

Opening reads the manifest and the ``clip_id``/``split`` columns of every shard to build the index
``clip id -> (shard, row group, row)``; a clip is decoded from its row group on access, and the last row group
read is kept, so iteration in clip-id order (the shard order) decodes each row group once.  The shards stay
plain Parquet: ``pyarrow.parquet.read_table``, pandas, duckdb or ``datasets`` read them without this module.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from beat2g1.dataset.manifest import Manifest, load_manifest, manifest_sha256, verify
from beat2g1.dataset.schema import DatasetClip, DatasetError, clips_from_batch
from beat2g1.motion import NormStats


@dataclass(frozen=True)
class _Location:
    shard: int
    group: int
    row: int
    split: str
    num_frames: int


def _build_index(root: Path, manifest: Manifest) -> dict[str, _Location]:
    index: dict[str, _Location] = {}
    for shard_index, info in enumerate(manifest.shards):
        path = root / info.name
        try:
            parquet = pq.ParquetFile(path)
            groups = [parquet.read_row_group(g, columns=["clip_id", "split", "num_frames"])
                      for g in range(parquet.num_row_groups)]
        except (OSError, pa.ArrowException) as error:
            raise DatasetError(f"{path}: cannot read shard ({error}); run beat2g1.dataset.verify on {root}") from error
        rows = sum(g.num_rows for g in groups)
        if rows != info.rows:
            raise DatasetError(f"{path}: {rows} rows, the manifest lists {info.rows}; run beat2g1.dataset.verify")
        for group, table in enumerate(groups):
            columns = (table.column(name).to_pylist() for name in ("clip_id", "split", "num_frames"))
            for row, (clip_id, split, frames) in enumerate(zip(*columns, strict=True)):
                if clip_id in index:
                    raise DatasetError(f"{path}: clip id {clip_id!r} also in "
                                       f"{manifest.shards[index[clip_id].shard].name}; rebuild the dataset")
                index[clip_id] = _Location(shard_index, group, row, split, frames)
    return index


class Dataset:
    """The clips of a dataset directory, or a selection of them (:meth:`split`), in clip-id order.

    ``len(ds)``, ``for clip in ds``, ``ds["<clip id>"]`` and ``"<clip id>" in ds`` work on the selection.
    Picklable (the row-group cache is dropped), so it can go to DataLoader worker processes.
    """

    def __init__(self, root: Path, manifest: Manifest, index: Mapping[str, _Location],
                 clip_ids: tuple[str, ...] | None = None) -> None:
        self._root = root
        self._manifest = manifest
        self._index = index
        self._ids = tuple(sorted(index)) if clip_ids is None else clip_ids
        self._selected = None if clip_ids is None else frozenset(clip_ids)
        self._cache: tuple[tuple[int, int], pa.RecordBatch] | None = None

    @property
    def root(self) -> Path:
        """The dataset directory."""
        return self._root

    @property
    def manifest(self) -> Manifest:
        return self._manifest

    @property
    def manifest_sha256(self) -> str:
        """sha256 of ``manifest.json`` (hex): names this exact dataset in encoder files, checkpoints and results."""
        return manifest_sha256(self._root)

    @property
    def norm_stats(self) -> NormStats | None:
        """Normalisation statistics of the training split (None if the build had no training clips)."""
        return self._manifest.norm_stats

    @property
    def clip_ids(self) -> tuple[str, ...]:
        """The selected clip ids, sorted."""
        return self._ids

    @property
    def num_frames(self) -> tuple[int, ...]:
        """Frames of each selected clip, aligned with :attr:`clip_ids` (from the shards' ``num_frames`` column,
        read when the dataset was opened: no motion is decoded)."""
        return tuple(self._index[i].num_frames for i in self._ids)

    @property
    def splits(self) -> tuple[str, ...]:
        """Split names present in the whole dataset, sorted."""
        return tuple(sorted({location.split for location in self._index.values()}))

    def split(self, name: str) -> Dataset:
        """The clips of this selection whose split is ``name``.

        Raises:
            ValueError: no clip of the whole dataset has that split (the message lists the known ones).
        """
        if name not in self.splits:
            raise DatasetError(f"{self._root}: unknown split {name!r}; this dataset has {', '.join(self.splits)}")
        return Dataset(self._root, self._manifest, self._index,
                       tuple(i for i in self._ids if self._index[i].split == name))

    def __len__(self) -> int:
        return len(self._ids)

    def __contains__(self, clip_id: object) -> bool:
        return clip_id in self._index if self._selected is None else clip_id in self._selected

    def __iter__(self) -> Iterator[DatasetClip]:
        for clip_id in self._ids:
            yield self._read(clip_id)

    def __getitem__(self, clip_id: str) -> DatasetClip:
        if not isinstance(clip_id, str):
            raise TypeError(f"Dataset: index by clip id (str), got {type(clip_id).__name__}; use ds.clip_ids[i]")
        if clip_id not in self:
            raise KeyError(f"{clip_id!r}: no such clip in this selection of {self._root}")
        return self._read(clip_id)

    def _read(self, clip_id: str) -> DatasetClip:
        location = self._index[clip_id]
        key = (location.shard, location.group)
        if self._cache is None or self._cache[0] != key:
            path = self._root / self._manifest.shards[location.shard].name
            try:
                table = pq.ParquetFile(path).read_row_group(location.group)
            except (OSError, pa.ArrowException) as error:
                raise DatasetError(f"{path}: cannot read row group {location.group} ({error}); run "
                                   "beat2g1.dataset.verify") from error
            self._cache = (key, table.combine_chunks().to_batches()[0])
        path = self._manifest.shards[location.shard].name
        (clip,) = clips_from_batch(self._cache[1].slice(location.row, 1), path)
        if clip.clip_id != clip_id:
            raise DatasetError(f"{path}: row {location.row} of row group {location.group} is {clip.clip_id!r}, "
                               f"expected {clip_id!r}; the shard changed since the dataset was opened")
        return clip

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_cache": None}

    def __repr__(self) -> str:
        return f"Dataset({str(self._root)!r}, {len(self)} clips)"


def open_dataset(path: str | os.PathLike[str], *, check: bool = False) -> Dataset:
    """Open a dataset directory written by ``write_shards`` + ``write_manifest``.

    Args:
        path: the directory holding ``manifest.json`` and the shards.
        check: run :func:`verify` first (re-hashes every shard) and raise on any problem.

    Raises:
        ValueError: bad manifest, unreadable shard, row counts that differ from the manifest, a clip id in two
            shards, or (``check``) any problem :func:`verify` finds.
    """
    root = Path(path)
    if check:
        problems = verify(root)
        if problems:
            raise DatasetError(f"{root}: the dataset does not verify:\n  " + "\n  ".join(problems))
    manifest = load_manifest(root)
    return Dataset(root, manifest, _build_index(root, manifest))


class TorchDataset:
    """A map-style PyTorch dataset over one split (``torch.utils.data.DataLoader`` accepts it as is).

    Item ``i`` (clips in clip-id order) is a dict: ``clip_id``, ``speaker``, ``emotion``, ``split``,
    ``transcript`` (str); ``frames39`` ``(T, 39)`` float32 tensor, normalised with the training split's
    :class:`NormStats` when ``normalize``; ``audio`` ``(N,)`` float32 tensor at ``sample_rate`` (16000) Hz;
    ``words`` list of ``(text, start_s, end_s)``; ``word_times`` ``(W, 2)`` float32 tensor, seconds from the
    clip onset; ``qpos`` ``(T, 36)`` float64 tensor; ``fps`` (float).  Clip lengths differ, so batching needs
    a ``collate_fn`` (padding or cropping).

    Raises:
        ImportError: torch is not installed (``pip install 'beat2g1[train]'``).
        ValueError: an unknown split, or ``normalize`` with a dataset that has no training statistics.
    """

    def __init__(self, dataset: Dataset, split: str | None = None, normalize: bool = True) -> None:
        try:
            import torch  # noqa: F401  (checked here so the error comes at construction, not in a worker)
        except ImportError as error:
            raise ImportError("TorchDataset needs PyTorch: pip install 'beat2g1[train]'") from error
        self.dataset = dataset if split is None else dataset.split(split)
        self.normalize = normalize
        if normalize and dataset.norm_stats is None:
            raise DatasetError(f"{dataset.root}: manifest field 'norm_stats' is null (no training clips), so frames "
                               "cannot be normalised; pass normalize=False or rebuild with a training split")
        self.norm_stats = dataset.norm_stats

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict:
        import torch

        clip = self.dataset[self.dataset.clip_ids[index]]
        frames = self.norm_stats.normalize(clip.frames39) if self.normalize else clip.frames39
        word_times = np.array([[w.start, w.end] for w in clip.words], dtype=np.float32).reshape(-1, 2)
        return {
            "clip_id": clip.clip_id, "speaker": clip.speaker, "emotion": clip.emotion, "split": clip.split,
            "transcript": clip.transcript,
            "frames39": torch.from_numpy(np.asarray(frames, dtype=np.float32).copy()),
            "audio": torch.from_numpy(clip.audio.samples.copy()), "sample_rate": clip.audio.sample_rate,
            "words": [(w.text, w.start, w.end) for w in clip.words], "word_times": torch.from_numpy(word_times),
            "qpos": torch.from_numpy(np.array(clip.qpos, dtype=np.float64)), "fps": clip.fps,
        }
