"""Score one submission into a result file, previews included (what ``beat2g1 score`` runs)."""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from beat2g1.dataset import Dataset, open_dataset
from beat2g1.pool import Unfinished, WorkerPool
from beat2g1.render import RenderedVideo
from beat2g1.robot import G1, load_g1
from benchmark.baselines.simple import REFERENCE_ROWS
from benchmark.scoring.previews import PreviewConfig, pick_preview_clips, render_preview
from benchmark.scoring.result import read_result, result_paths, write_result
from benchmark.scoring.score import (
    ReferenceData,
    ScoreConfig,
    ScoreResult,
    load_prediction,
    prepare_reference,
    score_submission,
)
from benchmark.submission import open_submission


def score_to_file(submission: str | os.PathLike[str], reference: ReferenceData, encoder: Any,
                  out_json: str | os.PathLike[str], config: ScoreConfig = ScoreConfig(), *, previews: int = 3,
                  preview_config: PreviewConfig = PreviewConfig(), entry_id: str | None = None,
                  kind: str = "submission", efficiency: Mapping[str, Any] | None = None, retargeter: Any = None,
                  robot: G1 | None = None) -> ScoreResult:
    """Validate and score ``submission``, render ``previews`` clips (prediction beside reference) and write
    ``out_json`` with its per-clip Parquet (see :func:`benchmark.scoring.score_submission`)."""
    robot = robot or load_g1()
    result = score_submission(submission, reference, encoder, config, entry_id=entry_id, kind=kind,
                              efficiency=efficiency, retargeter=retargeter, robot=robot)
    out, _, preview_dir = result_paths(out_json)
    opened = open_submission(submission)
    scored = result.per_clip.column("clip_id").to_pylist()
    entries = []
    for clip_id in pick_preview_clips(scored, previews):
        ref = reference.motions[clip_id]
        pred = load_prediction(opened, reference, clip_id, min(config.primary_sample,
                               opened.info.samples_per_input - 1), retargeter)
        clip = reference.split[clip_id]
        video = render_preview(pred, ref, preview_dir / f"{clip_id}.mp4", robot, preview_config,
                               audio=clip.audio.samples, sample_rate=clip.audio.sample_rate,
                               words=[(w.text, w.start, w.end) for w in clip.words])
        entries.append(preview_entry(clip_id, video, out.parent))
    write_result(result, out, entries)
    return result


def preview_entry(clip_id: str, video: RenderedVideo, folder: Path) -> dict[str, Any]:
    """The result file's record of a preview video: its file and poster (relative to ``folder``), the stretch of the
    clip it shows (frames at fps, from the onset) and what drew it."""
    shown = f"the first {video.duration_s:.1f} s"
    return {"clip_id": clip_id, "file": video.path.relative_to(folder).as_posix(),
            "poster": video.poster.relative_to(folder).as_posix(), "frames": video.frames, "fps": video.fps,
            "caption": f"prediction (left) beside the reference (right), {shown} with the clip's speech; "
                       f"{video.renderer}"}


def write_and_score_reference_rows(dataset: Dataset | str | os.PathLike[str], out: str | os.PathLike[str],
                                   results: str | os.PathLike[str] | None, split: str = "val", encoder: Any = None,
                                   previews: int = 2, reference: ReferenceData | None = None,
                                   preview_config: PreviewConfig = PreviewConfig(), workers: int = 1) -> list[dict]:
    """Write every row of :data:`benchmark.baselines.simple.REFERENCE_ROWS` under ``out/<id>``; with
    ``results``, score each into ``results/<id>.json`` (against ``reference``, prepared here if not given) and
    return the records.  ``workers > 1`` scores that many rows at once, each worker a process of its own (which
    prepares its own reference and reads the encoder from its file): the same result files, in less time."""
    dataset = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)  # read the shard index once
    for name, (writer, _) in REFERENCE_ROWS.items():
        writer(dataset, Path(out) / name, split)
        print(f"wrote {Path(out) / name}")
    if results is None:
        return []
    config = ScoreConfig(split=split)
    rows = [_Row(str(Path(out) / name), str(Path(results) / f"{name}.json"), name, kind)
            for name, (_, kind) in REFERENCE_ROWS.items()]
    if workers > 1:
        job = _RowJob(str(dataset.root), str(encoder.path), config, previews, preview_config)
        # spawn: the driver has run torch (a forked child inherits its thread pools locked); the libraries' own
        # thread counts: the FGD encoder's round-off depends on torch's, and a row must score as `beat2g1 score` does
        pool = WorkerPool(min(workers, len(rows)), threads_per_worker=None, start_method="spawn")
        for done in pool.map(functools.partial(_score_row, job), rows):
            if isinstance(done, Unfinished):   # a worker died scoring our own rows: stop loudly
                raise RuntimeError(f"baselines: row {done.item.entry_id}: {done.error_type}: {done.message}")
    else:
        reference = reference if reference is not None else prepare_reference(dataset, config)
        for row in rows:
            score_to_file(row.submission, reference, encoder, row.result, config, previews=previews,
                          preview_config=preview_config, entry_id=row.entry_id, kind=row.kind)
    return [read_result(row.result) for row in rows]


@dataclass(frozen=True)
class _Row:
    submission: str
    result: str
    entry_id: str
    kind: str


@dataclass(frozen=True)
class _RowJob:
    dataset: str
    encoder_path: str
    config: ScoreConfig
    previews: int
    preview_config: PreviewConfig


#: ``(job, (reference, encoder))`` of this worker process, prepared for its first row and kept for the next.
_PREPARED: list = [None, None]


def _score_row(job: _RowJob, row: _Row) -> None:
    """Score one reference row in a worker process (:func:`write_and_score_reference_rows`)."""
    from benchmark.fgd import load_encoder

    if _PREPARED[0] is not job:
        _PREPARED[:] = [job, (prepare_reference(job.dataset, job.config), load_encoder(job.encoder_path))]
    reference, encoder = _PREPARED[1]
    score_to_file(row.submission, reference, encoder, row.result, job.config, previews=job.previews,
                  preview_config=job.preview_config, entry_id=row.entry_id, kind=row.kind)
