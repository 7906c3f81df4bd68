"""Clips of a built dataset as :class:`~beat2g1.export.ExportClip` (one motion per clip: its stored qpos)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Protocol

from beat2g1.dataset import MANIFEST_NAME, Dataset, DatasetClip, open_dataset
from beat2g1.export.export import ExportClip, ExportError, ExportMotion


class ExportSource(Protocol):
    """What ``beat2g1 export`` can read: a folder that :meth:`matches`, :meth:`open`-ed into the clips to export and
    the manifest's record of the source.  :data:`DATASET` is one; ``benchmark.export_source.SUBMISSION`` another."""

    #: what the folder is, for messages ("a dataset")
    kind: str

    def matches(self, folder: Path) -> bool: ...

    def open(self, folder: Path, *, dataset: str | None, split: str | None, clip_ids: Sequence[str] | None,
             samples: int | str) -> tuple[Iterator[ExportClip], dict]: ...


def select_clip_ids(dataset: Dataset, split: str | None, clip_ids: Sequence[str] | None) -> tuple[str, ...]:
    """The clip ids to export: ``clip_ids`` (checked against the dataset, and the split if one is given), else every
    clip of ``split``, else every clip.

    Raises:
        ExportError: an unknown split (``--split``) or clip id (``--clips``), naming the dataset folder.
    """
    if split is not None and split not in dataset.splits:
        raise ExportError(f"--split: dataset {dataset.root} has no split {split!r}; it has {', '.join(dataset.splits)}")
    pool = dataset.split(split) if split is not None else dataset
    if not clip_ids:
        return tuple(pool.clip_ids)
    missing = [c for c in clip_ids if c not in pool]
    if missing:
        where = f"split {split!r} of dataset {dataset.root}" if split is not None else f"dataset {dataset.root}"
        raise ExportError(f"--clips: {len(missing)} clip id(s) not in {where}: {', '.join(missing[:5])}"
                          f"{' ...' if len(missing) > 5 else ''}; list them with beat2g1.dataset.open(DIR).clip_ids")
    return tuple(dict.fromkeys(clip_ids))


def speech_clip(clip: DatasetClip, motions: tuple[ExportMotion, ...], source: dict) -> ExportClip:
    """``clip``'s speech and identifiers with ``motions`` (the dataset's own, or a submission's)."""
    return ExportClip(clip.clip_id, clip.speaker, clip.take, clip.start_frame, clip.end_frame, clip.transcript,
                      tuple((w.text, w.start, w.end) for w in clip.words), clip.audio.samples,
                      clip.audio.sample_rate, clip.fps, motions, source)


def dataset_clips(dataset: Dataset, clip_ids: Sequence[str]) -> Iterator[ExportClip]:
    """The clips, read one at a time (memory flat in their number)."""
    for clip_id in clip_ids:
        clip = dataset[clip_id]
        yield speech_clip(clip, (ExportMotion(clip_id, 0, clip.qpos),), {"split": clip.split})


def dataset_source_record(dataset: Dataset) -> dict:
    """What the manifest records of a dataset source."""
    return {"kind": "dataset", "path": str(dataset.root), "manifest_sha256": dataset.manifest_sha256}


class DatasetExport:
    """A built dataset (a folder with ``manifest.json``): one motion per clip, its stored qpos."""

    kind = "a dataset (manifest.json)"

    def matches(self, folder: Path) -> bool:
        return (folder / MANIFEST_NAME).is_file()

    def open(self, folder: Path, *, dataset: str | None, split: str | None, clip_ids: Sequence[str] | None,
             samples: int | str) -> tuple[Iterator[ExportClip], dict]:
        """The clips of ``split`` / ``clip_ids``.

        Raises:
            ExportError: ``dataset`` or ``samples`` given (they apply to a submission), an unknown split or clip.
        """
        if dataset is not None or samples != 1:
            raise ExportError("--dataset/--samples: SOURCE is a dataset (one motion per clip); they apply to a "
                              "submission")
        data = open_dataset(folder)
        return dataset_clips(data, select_clip_ids(data, split, clip_ids)), dataset_source_record(data)


#: The dataset source of ``beat2g1 export``.
DATASET = DatasetExport()

__all__ = ["DATASET", "DatasetExport", "ExportSource", "dataset_clips", "dataset_source_record", "select_clip_ids",
           "speech_clip"]
