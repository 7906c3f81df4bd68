"""Scoring a submission against a dataset split: every metric of the paper with its 95% interval.

Protocol (benchmark version :data:`BENCHMARK_VERSION`, all of it recorded in the result file):

* each prediction is compared with its reference clip over their common temporal prefix;
* sample :attr:`ScoreConfig.primary_sample` of every input is scored for FGD, Div, BA, jerk and the foot
  metrics; MM uses the first :attr:`ScoreConfig.mm_samples` samples (20) and is not computed with fewer;
* FGD: encoder features of every window of the predictions vs. of the references, pooled over clips;
* Div, BA, jerk, foot error: frame-weighted means over clips (BA over the trimmed frames, jerk over valid
  frame-body pairs); C-Slide: the mean over all contact intervals; MM: the mean over inputs;
* ΔDiv, ΔBA, ΔJerk: absolute gaps between the prediction's and the reference's dataset values on the same
  frames (the reference statistics are stored beside them);
* BA normalises body speeds by the training split's mean speed per upper-body body (a dataset without a
  ``train`` split is refused); onsets are detected on each scored clip's audio cut to its BA window
  (``trim_s`` from either end, as EMAGE cuts it), and the frames left out of BA are reported;
* physical feasibility (benchmark v2): per frame the ZMP's margin to the support polygon and each joint's
  torque and speed against its motor limit (:mod:`beat2g1.dynamics`), for the prediction and, recorded
  beside it, the reference;
* intervals: cluster bootstrap over takes (per-clip metrics and gaps, paired), repeated half-size clip
  subsets (FGD).

Each metric is declared once in :mod:`benchmark.scoring.metric_set` (per-clip values, aggregation, interval,
label, unit, ...); :func:`score_submission` runs every registered declaration, so a metric added with
:func:`benchmark.scoring.register_metric` is scored and written with no other change.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from beat2g1.dataset import Dataset, open_dataset
from beat2g1.dynamics import DynamicsConfig
from beat2g1.errors import ScoringError
from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import ContactDetector
from beat2g1.robot import G1, load_g1
from benchmark.metrics import BeatAlignmentConfig, clip_onsets
from benchmark.scoring.aggregation import FRAMES, FGDLatents, ScoringRun, recorded_statistic
from benchmark.scoring.clip_scores import ClipInput, mean_body_speeds
from benchmark.scoring.declaration import Metric
from benchmark.scoring.metric_set import BENCHMARK_VERSION, METRIC_SET
from benchmark.submission import MIN_SAMPLES_FOR_MM, Submission, open_submission, retarget_record, validate

#: The split whose motion gives BA's speed normaliser.
TRAIN_SPLIT = "train"


class ScoreError(ScoringError):
    """The submission cannot be scored (validation errors, or nothing scorable)."""


@dataclass(frozen=True)
class ScoreConfig:
    """Scoring protocol parameters (``version``: :data:`benchmark.scoring.metric_set.BENCHMARK_VERSION`, the version
    the registered metrics make up)."""

    version: int = BENCHMARK_VERSION
    split: str = "val"
    primary_sample: int = 0
    mm_samples: int = MIN_SAMPLES_FOR_MM
    bootstrap_resamples: int = 1000
    fgd_subset_fraction: float = 0.5
    fgd_subset_repeats: int = 200
    seed: int = 0
    level: float = 0.95
    beat: BeatAlignmentConfig = field(default_factory=BeatAlignmentConfig)
    contact: ContactDetector = field(default_factory=ContactDetector)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)


@dataclass(frozen=True)
class ReferenceData:
    """What scoring needs from the dataset, computed once and shared by every entry scored on it.

    Attributes:
        dataset: the whole dataset; ``split`` the evaluated selection.
        motions, onsets, takes: per clip id of the split: reference motion, speech onsets (s) over the whole
            reference length (:func:`benchmark.metrics.clip_onsets`), take id.
        mean_speed: ``(J,)`` training-split mean speed (m/s) of :attr:`upper_body` bodies (BA normaliser).
        beat: the BA parameters the onsets were detected with.
        physical: reference physical series per ``(clip id, frames)``, filled on first use
            (:attr:`ClipInput.physical_reference`) and shared by every entry scored on this reference.
    """

    dataset: Dataset
    split: Dataset
    motions: Mapping[str, RobotMotion]
    onsets: Mapping[str, np.ndarray]
    takes: Mapping[str, str]
    speakers: Mapping[str, str]
    mean_speed: np.ndarray
    upper_body: np.ndarray
    beat: BeatAlignmentConfig = field(default_factory=BeatAlignmentConfig)
    physical: dict = field(default_factory=dict)

    def onsets_for(self, clip_id: str, frames: int) -> np.ndarray:
        """Onsets (s) of ``clip_id`` scored over its first ``frames`` frames: detected on that prefix's BA
        window of the audio, read again from the dataset (the stored ones when ``frames`` is the reference's length;
        the audio is not kept: 230 MB per hour of the split)."""
        motion = self.motions[clip_id]
        if frames == motion.num_frames:
            return self.onsets[clip_id]
        audio = self.split[clip_id].audio
        return clip_onsets(audio.samples, audio.sample_rate, frames, motion.fps, self.beat)


def prepare_reference(dataset: Dataset | str | os.PathLike[str], config: ScoreConfig = ScoreConfig(),
                      robot: G1 | None = None) -> ReferenceData:
    """Load the evaluated split's reference motions and onsets and the BA normaliser of the training split.

    Raises:
        ScoreError: the dataset has no ``config.split`` or no ``train`` split (BA's speed normaliser is the
            training split's mean body speed), naming the dataset, the splits it has and the fix.
    """
    robot = robot or load_g1()
    whole = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    for needed, why in ((config.split, "the evaluated split (--split)"),
                        (TRAIN_SPLIT, "BA normalises body speeds by the training split's mean speed")):
        if needed not in whole.splits:
            raise ScoreError(f"{whole.root}: the dataset has no {needed!r} split ({why}); it has "
                             f"{', '.join(whole.splits) or 'none'}. Score against a dataset built with train and "
                             f"{config.split} takes (`beat2g1 build` over a corpus whose split CSV has both)")
    chosen = whole.split(config.split)
    upper = np.array([robot.body_index(name) for name in config.beat.bodies])
    motions, onsets, takes, speakers = {}, {}, {}, {}
    for clip in chosen:
        motions[clip.clip_id] = RobotMotion.from_qpos(clip.qpos, clip.fps)
        onsets[clip.clip_id] = clip_onsets(clip.audio.samples, clip.audio.sample_rate, clip.num_frames, clip.fps,
                                           config.beat)
        takes[clip.clip_id], speakers[clip.clip_id] = clip.take, clip.speaker
    training = (RobotMotion.from_qpos(clip.qpos, clip.fps) for clip in whole.split(TRAIN_SPLIT))  # one at a time
    return ReferenceData(whole, chosen, motions, onsets, takes, speakers,
                         mean_body_speeds(training, upper, robot), upper, config.beat)


def submission_sha256(submission: Submission) -> str:
    """sha256 over ``submission.json`` and every sample file: ``"<relative path> <file sha256>\\n"`` lines, sorted."""
    from beat2g1.hashing import file_sha256

    paths = [submission.folder / "submission.json"]
    paths += [path for clip in submission.clip_ids for _, path in sorted(submission.samples[clip].items())]
    lines = sorted(f"{path.relative_to(submission.folder).as_posix()} {file_sha256(path)}\n" for path in paths)
    return hashlib.sha256("".join(lines).encode()).hexdigest()


def clip_ids_sha256(clip_ids: Sequence[str]) -> str:
    """sha256 (hex) of a split's clip ids, sorted, joined by newlines: names the exact clip list a result scored."""
    return hashlib.sha256("\n".join(clip_ids).encode()).hexdigest()


def entry_slug(method: str) -> str:
    """A leaderboard entry id from a method name: lower-case letters, digits and single hyphens."""
    slug = re.sub(r"[^a-z0-9]+", "-", method.lower()).strip("-")[:48].strip("-")
    return slug or "entry"


@dataclass(frozen=True)
class ScoreResult:
    """A scored entry: the result record (the JSON object of the result format) and the per-clip table."""

    record: dict[str, Any]
    per_clip: pa.Table

    def metric(self, key: str) -> float | None:
        """A metric's value (None when not computed)."""
        return self.record["metrics"][key]["value"]


def score_submission(submission: Submission | str | os.PathLike[str], reference: ReferenceData, encoder: Any,
                     config: ScoreConfig = ScoreConfig(), *, entry_id: str | None = None, kind: str = "submission",
                     efficiency: Mapping[str, Any] | None = None, retargeter: Any = None,
                     robot: G1 | None = None, check: bool = True) -> ScoreResult:
    """Score one submission (module docstring) and build its result record.

    Args:
        submission: the submission folder or an opened :class:`Submission`.
        reference: from :func:`prepare_reference` with the same ``config``.
        encoder: the FGD encoder (:func:`benchmark.fgd.load_encoder`).
        entry_id: leaderboard id; default from the method name.
        kind: ``"submission"``, ``"baseline"`` or ``"reference"``.
        efficiency: a ``beat2g1 timed-run --json`` record of the method's run, if measured.
        retargeter: a :class:`~beat2g1.retarget.Retargeter` for ``smplx`` submissions.
        check: validate first and raise on any error.

    Raises:
        ScoreError: validation errors (all listed) or no scorable clip.
    """
    robot = robot or load_g1()
    folder = submission.folder if isinstance(submission, Submission) else Path(submission)
    if check:
        report = validate(folder, reference.dataset, split=config.split, min_samples_for_mm=config.mm_samples)
        if not report.ok:
            raise ScoreError(f"{folder}: the submission does not validate:\n{report.to_text()}")
    submission = submission if isinstance(submission, Submission) else open_submission(folder)
    if submission.info.representation == "smplx" and retargeter is None:
        raise ScoreError(f"{folder}: representation smplx needs the SMPL-X body model to retarget; pass --body-model")
    clip_ids = [c for c in reference.split.clip_ids if c in submission.samples]
    if not clip_ids:
        raise ScoreError(f"{folder}: no clip of split {config.split!r} submitted")
    k_total = submission.info.samples_per_input
    primary = min(config.primary_sample, k_total - 1)

    def load(clip_id: str, k: int) -> RobotMotion:
        return load_prediction(submission, reference, clip_id, k, retargeter)

    def samples_of(clip_id: str, primary_motion: RobotMotion):
        if k_total < config.mm_samples:
            return lambda: None
        return lambda: [primary_motion if k == primary else load(clip_id, k) for k in range(config.mm_samples)]

    declared = tuple(METRIC_SET)
    per_clip = [m for m in declared if m.per_clip is not None and not m.multi_sample]
    per_clip += [m for m in declared if m.per_clip is not None and m.multi_sample]
    clips, rows = [], []
    streams = (encoder.stream(robot), encoder.stream(robot))   # FGD latents of prediction and reference, clip by clip
    for clip_id in clip_ids:
        pred = load(clip_id, primary)
        frames = min(pred.num_frames, reference.motions[clip_id].num_frames)
        clip = ClipInput(clip_id, pred, reference.motions[clip_id], reference.onsets_for(clip_id, frames),
                         reference.mean_speed, reference.upper_body, robot, config.beat, config.contact,
                         samples_of(clip_id, pred), config.dynamics, reference.physical)
        row = {FRAMES: clip.frames}
        for metric in per_clip:
            row.update(metric.clip_values(clip))
        streams[0].add(clip.prediction, clip.fixed_prediction, name=f"clip {clip_id}")
        streams[1].add(clip.reference, clip.fixed_reference, name=f"clip {clip_id}")
        clip.release()
        clips.append(clip)
        rows.append(row)
    table = _per_clip_table(clip_ids, reference, rows, per_clip)
    columns = {name: np.array([row[name] for row in rows], dtype=np.float64) for name in rows[0]}
    latents = FGDLatents(streams[0].finish(), streams[1].finish(), np.array(streams[0].windows, dtype=np.int64))
    run = ScoringRun(config, reference, clips, np.array([reference.takes[c] for c in clip_ids]), columns, encoder,
                     robot, submission, latents, efficiency)
    metrics = {m.key: m.entry(m.aggregate.score(run), config.version) for m in declared}
    sided = [m.aggregate for m in declared if recorded_statistic(m.aggregate) is not None]
    means = [aggregate.statistics(run.columns) for aggregate in sided]
    statistics = {side: {recorded_statistic(a): mean[k] for a, mean in zip(sided, means, strict=True)}
                  for k, side in enumerate(("prediction", "reference"))}
    record = _record(submission, reference, encoder, config, entry_id, kind, clip_ids, run.clips, retargeter,
                     metrics, statistics)
    return ScoreResult(record, table)


def load_prediction(submission: Submission, reference: ReferenceData, clip_id: str, k: int,
                    retargeter: Any = None) -> RobotMotion:
    """Sample ``k`` of ``clip_id`` as robot motion; a frames39 sample starts at the reference's first position."""
    return submission.load_sample(clip_id, k, reference.motions[clip_id], retargeter)


def _per_clip_table(clip_ids: list[str], reference: ReferenceData, rows: list[dict[str, float]],
                    metrics: list[Metric]) -> pa.Table:
    """``clip_id, take, speaker, frames``, every metric's value columns (float64, in ``metrics`` order), then
    every metric's weight columns (int64, same order)."""
    columns: dict[str, Any] = {
        "clip_id": pa.array(clip_ids, pa.string()),
        "take": pa.array([reference.takes[c] for c in clip_ids], pa.string()),
        "speaker": pa.array([reference.speakers[c] for c in clip_ids], pa.string()),
        FRAMES: pa.array([r[FRAMES] for r in rows], pa.int64()),
    }
    for name in (name for m in metrics for name in m.aggregate.value_columns()):
        columns[name] = pa.array([float(r[name]) for r in rows], pa.float64())
    for name in (name for m in metrics for name in m.aggregate.weight_columns() if name != FRAMES):
        columns[name] = pa.array([int(r[name]) for r in rows], pa.int64())
    return pa.table(columns)


def _code_record() -> dict[str, Any]:
    import platform
    import subprocess

    from beat2g1 import __version__

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                                cwd=Path(__file__).resolve().parent).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    try:
        import torch

        torch_version = torch.__version__
    except ImportError:
        torch_version = None
    return {"beat2g1_version": __version__, "git_commit": commit, "python": platform.python_version(),
            "numpy": np.__version__, "torch": torch_version, "platform": platform.platform()}


def _record(submission: Submission, reference: ReferenceData, encoder: Any, config: ScoreConfig,
            entry_id: str | None, kind: str, clip_ids: list[str], clips: list[ClipInput], retargeter: Any,
            metrics: dict[str, dict], statistics: dict) -> dict[str, Any]:
    info = submission.info
    split_ids = reference.split.clip_ids
    frames_in_split = sum(m.num_frames for m in reference.motions.values())
    entry = {"id": entry_id or entry_slug(info.method), "kind": kind, "method": info.method,
             "authors": list(info.authors), "url": info.url, "representation": info.representation,
             "samples_per_input": info.samples_per_input, "seeds": list(info.seeds),
             "training_data": info.training_data, "hardware": info.hardware,
             "submission_sha256": submission_sha256(submission)}
    if retargeter is not None:
        entry["retarget"] = retarget_record(retargeter)
    return {
        "result_format_version": 1,
        "benchmark_version": config.version,
        "entry": entry,
        "dataset": {"manifest_sha256": reference.dataset.manifest_sha256, "split": config.split,
                    "clip_ids_sha256": clip_ids_sha256(split_ids),
                    "clips_in_split": len(split_ids), "frames_in_split": int(frames_in_split)},
        "encoder": encoder.record(),
        "coverage": {"clips_scored": len(clip_ids), "clips_in_split": len(split_ids),
                     "frames_scored": int(sum(c.frames for c in clips)),
                     "fraction": len(clip_ids) / len(split_ids), "complete": len(clip_ids) == len(split_ids)},
        "metrics": metrics,
        "statistics": statistics,
        "code": _code_record(),
    }
