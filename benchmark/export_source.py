"""A benchmark submission's motions as :class:`~beat2g1.export.ExportClip`, with the speech of the dataset clip each
input belongs to (a submission carries motion only).  Sample 0 of each input, or the first N / all samples."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path

from beat2g1.dataset import Dataset, open_dataset
from beat2g1.errors import SubmissionError
from beat2g1.export import ExportClip, ExportError, ExportMotion, select_clip_ids, speech_clip
from benchmark.submission import Submission, SubmissionFormatError, open_submission


def open_for_export(folder: str | os.PathLike[str]) -> Submission:
    """The submission in ``folder``; :class:`ExportError` naming SOURCE when it cannot be read."""
    try:
        submission = open_submission(folder)
    except SubmissionFormatError as error:
        raise ExportError(f"SOURCE: {error}") from None
    if submission.info.representation == "smplx":
        raise ExportError(f"SOURCE: {folder} is an smplx submission (human motion); score it with beat2g1 score "
                          "--body-model, or export a qpos or frames39 submission")
    return submission


def submission_samples(submission: Submission, samples: int | str) -> int:
    """How many samples per input to export: ``samples`` (an int, or "all": the declared ``samples_per_input``)."""
    declared = submission.info.samples_per_input
    if samples == "all":
        return declared
    if samples > declared:
        raise ExportError(f"--samples: asked for {samples} samples per input, {submission.folder} declares "
                          f"{declared} (samples_per_input in submission.json)")
    return int(samples)


def select_submission_clips(submission: Submission, dataset: Dataset, split: str | None,
                            clip_ids: Sequence[str] | None, samples: int) -> tuple[str, ...]:
    """The submission's clip ids to export (all of ``split`` in the submission, or ``clip_ids``), each checked to
    have samples ``0..samples-1`` before anything is written.

    Raises:
        ExportError: a clip id not in the dataset or the submission (``--clips``), or a missing sample (``--samples``).
    """
    known = select_clip_ids(dataset, split, clip_ids)
    if clip_ids:
        absent = [c for c in known if c not in submission.samples]
        if absent:
            raise ExportError(f"--clips: {len(absent)} clip id(s) have no motion in {submission.folder}: "
                              f"{', '.join(absent[:5])}")
        chosen = known
    else:
        chosen = tuple(c for c in known if c in submission.samples)
    for clip_id in chosen:
        missing = [k for k in range(samples) if k not in submission.samples[clip_id]]
        if missing:
            have = len(submission.samples[clip_id])
            raise ExportError(f"--samples: clip {clip_id!r} of {submission.folder} has {have} sample(s), {samples} "
                              f"asked; missing motions/{clip_id}/{missing[0]}"
                              f"{submission.info.suffix}")
    return chosen


def submission_clips(submission: Submission, dataset: Dataset, clip_ids: Sequence[str],
                     samples: int) -> Iterator[ExportClip]:
    """One :class:`ExportClip` per clip with its samples ``0..samples-1`` as qpos (frames39 integrated from the
    reference clip's first pelvis position, as scoring does), read one clip at a time."""
    for clip_id in clip_ids:
        reference = dataset[clip_id]
        motions = []
        for k in range(samples):
            try:
                motion = submission.load_sample(clip_id, k, reference)
            except SubmissionError as error:
                raise ExportError(f"SOURCE: {error}") from None
            motions.append(ExportMotion(clip_id if samples == 1 else f"{clip_id}.{k}", k, motion.qpos))
        yield speech_clip(reference, tuple(motions), {"split": reference.split})


def submission_source_record(submission: Submission, dataset: Dataset) -> dict:
    """What the manifest records of a submission source."""
    info = submission.info
    return {"kind": "submission", "path": str(submission.folder), "method": info.method,
            "representation": info.representation, "samples_per_input": info.samples_per_input,
            "dataset": str(dataset.root), "dataset_manifest_sha256": dataset.manifest_sha256}


class SubmissionExport:
    """A benchmark submission (a folder with ``submission.json``): sample 0 of each input, or the first N / all,
    with the speech of the dataset it was made for (``--dataset``)."""

    kind = "a benchmark submission (submission.json)"

    def matches(self, folder: Path) -> bool:
        return (folder / "submission.json").is_file()

    def open(self, folder: Path, *, dataset: str | None, split: str | None, clip_ids: Sequence[str] | None,
             samples: int | str) -> tuple[Iterator[ExportClip], dict]:
        """The motions to export.

        Raises:
            ExportError: no ``dataset``, an unreadable or smplx submission, too few samples, unknown clips.
        """
        if dataset is None:
            raise ExportError("--dataset: SOURCE is a submission; name the dataset it was made for (its speech and "
                              "reference clips), e.g. --dataset demo_out/dataset")
        data, submission = open_dataset(dataset), open_for_export(folder)
        count = submission_samples(submission, samples)
        chosen = select_submission_clips(submission, data, split, clip_ids, count)
        return submission_clips(submission, data, chosen, count), submission_source_record(submission, data)


#: The submission source of ``beat2g1 export``.
SUBMISSION = SubmissionExport()
