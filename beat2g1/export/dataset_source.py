"""Clips of a built dataset as :class:`~beat2g1.export.ExportClip` (one motion per clip: its stored qpos)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from beat2g1.dataset import Dataset, DatasetClip
from beat2g1.export.export import ExportClip, ExportError, ExportMotion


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


__all__ = ["dataset_clips", "dataset_source_record", "select_clip_ids", "speech_clip"]
