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
* BA normalises body speeds by the training split's mean speed per upper-body body;
* intervals: cluster bootstrap over takes (per-clip metrics and gaps, paired), repeated half-size clip
  subsets (FGD).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from beat2g1.dataset import Dataset, open_dataset
from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import ContactDetector
from beat2g1.robot import G1, load_g1
from benchmark.fgd.features import num_windows
from benchmark.metrics import BeatAlignmentConfig, audio_onsets, fixed_base_positions, frechet_distance, gaussian
from benchmark.scoring.clip_scores import ClipScores, clip_multimodality, clip_scores, mean_body_speeds, prefix
from benchmark.scoring.intervals import cluster_bootstrap, subset_interval
from benchmark.submission import MIN_SAMPLES_FOR_MM, Submission, open_submission, retarget_record, validate

BENCHMARK_VERSION = 1
MIB_TO_MB = 2**20 / 1e6

#: key -> (label, group, direction, unit), in the paper's column order.
METRICS: dict[str, tuple[str, str, str, str]] = {
    "fgd": ("FGD", "co-speech", "lower", ""),
    "delta_div": ("ΔDiv", "co-speech", "lower", "m"),
    "mm": ("MM", "co-speech", "higher", "m"),
    "delta_ba": ("ΔBA", "co-speech", "lower", ""),
    "delta_jerk": ("ΔJerk", "robot", "lower", "m/s^3"),
    "foot_error": ("Foot Err.", "robot", "lower", "m"),
    "contact_sliding": ("C-Slide", "robot", "lower", "m/s"),
    "ms_per_frame": ("ms/frame", "efficiency", "lower", "ms/frame"),
    "peak_ram_delta_mb": ("Peak RAM Δ", "efficiency", "lower", "MB"),
}


class ScoreError(ValueError):
    """The submission cannot be scored (validation errors, or nothing scorable)."""


@dataclass(frozen=True)
class ScoreConfig:
    """Scoring protocol parameters (version = :data:`BENCHMARK_VERSION`)."""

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


@dataclass(frozen=True)
class ReferenceData:
    """What scoring needs from the dataset, computed once and shared by every entry scored on it.

    Attributes:
        dataset: the whole dataset; ``split`` the evaluated selection.
        motions, onsets, takes: per clip id of the split: reference motion, speech onsets (s), take id.
        mean_speed: ``(J,)`` training-split mean speed (m/s) of :attr:`upper_body` bodies (BA normaliser).
    """

    dataset: Dataset
    split: Dataset
    motions: Mapping[str, RobotMotion]
    onsets: Mapping[str, np.ndarray]
    takes: Mapping[str, str]
    speakers: Mapping[str, str]
    mean_speed: np.ndarray
    upper_body: np.ndarray


def prepare_reference(dataset: Dataset | str | os.PathLike[str], config: ScoreConfig = ScoreConfig(),
                      robot: G1 | None = None) -> ReferenceData:
    """Load the evaluated split's reference motions and onsets and the BA normaliser of the training split."""
    robot = robot or load_g1()
    whole = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    chosen = whole.split(config.split)
    upper = np.array([robot.body_index(name) for name in config.beat.bodies])
    motions, onsets, takes, speakers = {}, {}, {}, {}
    for clip in chosen:
        motions[clip.clip_id] = RobotMotion.from_qpos(clip.qpos, clip.fps)
        onsets[clip.clip_id] = audio_onsets(clip.audio.samples, clip.audio.sample_rate, config.beat)
        takes[clip.clip_id], speakers[clip.clip_id] = clip.take, clip.speaker
    training = [RobotMotion.from_qpos(clip.qpos, clip.fps) for clip in whole.split("train")]
    return ReferenceData(whole, chosen, motions, onsets, takes, speakers,
                         mean_body_speeds(training, upper, robot), upper)


def submission_sha256(submission: Submission) -> str:
    """sha256 over ``submission.json`` and every sample file: ``"<relative path> <file sha256>\\n"`` lines, sorted."""
    from beat2g1.hashing import file_sha256

    paths = [submission.folder / "submission.json"]
    paths += [path for clip in submission.clip_ids for _, path in sorted(submission.samples[clip].items())]
    lines = sorted(f"{path.relative_to(submission.folder).as_posix()} {file_sha256(path)}\n" for path in paths)
    return hashlib.sha256("".join(lines).encode()).hexdigest()


def entry_slug(method: str) -> str:
    """A leaderboard entry id from a method name: lower-case letters, digits and single hyphens."""
    slug = re.sub(r"[^a-z0-9]+", "-", method.lower()).strip("-")[:48].strip("-")
    return slug or "entry"


def _metric(key: str, value: float | None, interval: tuple[float, float] | None, method: str | None, n: int | None,
            parameters: Mapping[str, Any], source: str = "measured", note: str | None = None) -> dict[str, Any]:
    label, group, direction, unit = METRICS[key]
    finite = value is not None and bool(np.isfinite(value))
    return {"label": label, "group": group, "direction": direction, "unit": unit,
            "value": float(value) if finite else None,
            "interval": [float(interval[0]), float(interval[1])] if finite and interval else None,
            "interval_method": method if finite and interval else None, "n": n,
            "version": BENCHMARK_VERSION, "parameters": dict(parameters), "source": source,
            "note": note}


def _ratio(num: str, den: str):
    return lambda s: s[num] / s[den]


def _gap(num: str, ref: str, den: str):
    return lambda s: np.abs(s[num] / s[den] - s[ref] / s[den])


@dataclass(frozen=True)
class ScoreResult:
    """A scored entry: the result record (the JSON object of the result format) and the per-clip table."""

    record: dict[str, Any]
    per_clip: pa.Table

    def metric(self, key: str) -> float | None:
        """A metric's value (None when not computed)."""
        return self.record["metrics"][key]["value"]


def _efficiency(key: str, measured: Mapping[str, Any] | None, submission: Submission) -> dict[str, Any]:
    field_name = {"ms_per_frame": "ms_per_frame", "peak_ram_delta_mb": "peak_used_increase_mib"}[key]
    if measured is not None and measured.get(field_name) is not None:
        value = float(measured[field_name]) * (MIB_TO_MB if key == "peak_ram_delta_mb" else 1.0)
        parameters = {"command": list(measured.get("command", [])), "config": measured.get("config", {}),
                      "output_frames": measured.get("output_frames")}
        return _metric(key, value, None, None, 1, parameters, "measured", "beat2g1 timed-run, one run")
    runtime = submission.info.runtime
    reported = None if runtime is None else (runtime.ms_per_frame if key == "ms_per_frame" else runtime.peak_ram_mib)
    if reported is not None:
        value = reported * (MIB_TO_MB if key == "peak_ram_delta_mb" else 1.0)
        return _metric(key, value, None, None, None, {"hardware": submission.info.hardware}, "self-reported",
                       "copied from submission.json, not measured by the benchmark")
    return _metric(key, None, None, None, None, {}, "measured",
                   "not measured: run the method under `beat2g1 timed-run` and pass --efficiency")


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

    rows: list[ClipScores] = []
    predictions, references, fixed_positions, mm_values = [], [], [], []
    do_mm = k_total >= config.mm_samples
    for clip_id in clip_ids:
        pred = load(clip_id, primary)
        frames = min(pred.num_frames, reference.motions[clip_id].num_frames)
        pred_prefix, ref_prefix = prefix(pred, frames), prefix(reference.motions[clip_id], frames)
        # fixed-base FK once per motion, shared by the per-clip metrics and FGD's node features
        fixed = (fixed_base_positions(pred_prefix, robot), fixed_base_positions(ref_prefix, robot))
        rows.append(clip_scores(pred_prefix, ref_prefix, reference.onsets[clip_id], reference.mean_speed,
                                reference.upper_body, robot, config.beat, config.contact, fixed))
        predictions.append(pred_prefix)
        references.append(ref_prefix)
        fixed_positions.append(fixed)
        if do_mm:
            samples = [pred if k == primary else load(clip_id, k) for k in range(config.mm_samples)]
            mm_values.append(clip_multimodality(samples, robot))
    per_clip = _per_clip_table(clip_ids, reference, rows, mm_values if do_mm else None)
    takes = np.array([reference.takes[c] for c in clip_ids])
    metrics, statistics = _aggregate(rows, takes, config, reference.mean_speed)
    metrics["fgd"] = _fgd(encoder, predictions, references, [f[0] for f in fixed_positions],
                          [f[1] for f in fixed_positions], config, robot)
    metrics["mm"] = _mm(mm_values, takes, config, k_total)
    metrics["ms_per_frame"] = _efficiency("ms_per_frame", efficiency, submission)
    metrics["peak_ram_delta_mb"] = _efficiency("peak_ram_delta_mb", efficiency, submission)
    record = _record(submission, reference, encoder, config, entry_id, kind, clip_ids, rows, retargeter,
                     {key: metrics[key] for key in METRICS}, statistics)
    return ScoreResult(record, per_clip)


def load_prediction(submission: Submission, reference: ReferenceData, clip_id: str, k: int,
                    retargeter: Any = None) -> RobotMotion:
    """Sample ``k`` of ``clip_id`` as robot motion; a frames39 sample starts at the reference's first position."""
    return submission.load_sample(clip_id, k, reference.motions[clip_id], retargeter)


def _per_clip_table(clip_ids: list[str], reference: ReferenceData, rows: list[ClipScores],
                    mm_values: list[float] | None) -> pa.Table:
    columns: dict[str, Any] = {
        "clip_id": pa.array(clip_ids, pa.string()),
        "take": pa.array([reference.takes[c] for c in clip_ids], pa.string()),
        "speaker": pa.array([reference.speakers[c] for c in clip_ids], pa.string()),
        "frames": pa.array([r.frames for r in rows], pa.int64()),
    }
    for name in ("div", "ref_div", "ba", "ref_ba", "jerk", "ref_jerk", "foot_error", "contact_sliding"):
        columns[name] = pa.array([float(getattr(r, name)) for r in rows], pa.float64())
    columns["mm"] = pa.array(mm_values if mm_values is not None else [float("nan")] * len(rows), pa.float64())
    for name in ("ba_frames", "jerk_pairs", "contact_intervals"):
        columns[name] = pa.array([getattr(r, name) for r in rows], pa.int64())
    return pa.table(columns)


def _aggregate(rows: list[ClipScores], takes: np.ndarray, config: ScoreConfig,
               mean_speed: np.ndarray) -> tuple[dict[str, dict], dict[str, dict[str, float | None]]]:
    def col(name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in rows], dtype=np.float64)

    frames = col("frames")
    ba_ok = np.isfinite(col("ba")) & np.isfinite(col("ref_ba"))
    ba_w = np.where(ba_ok, col("ba_frames"), 0.0)
    slide_n = col("contact_intervals")
    sums = {
        "frames": frames, "div": col("div") * frames, "ref_div": col("ref_div") * frames,
        "ba_w": ba_w, "ba": np.where(ba_ok, col("ba"), 0.0) * ba_w,
        "ref_ba": np.where(ba_ok, col("ref_ba"), 0.0) * ba_w,
        "pairs": col("jerk_pairs"), "jerk": col("jerk") * col("jerk_pairs"),
        "ref_jerk": col("ref_jerk") * col("jerk_pairs"),
        "foot": col("foot_error") * frames,
        "slide_n": slide_n, "slide": np.where(slide_n > 0, np.nan_to_num(col("contact_sliding")), 0.0) * slide_n,
    }
    total = {name: float(values.sum()) for name, values in sums.items()}
    method = (f"cluster bootstrap over takes ({len(np.unique(takes))} takes), {config.bootstrap_resamples} resamples, "
              f"seed {config.seed}, percentile {int(config.level * 100)}%")

    def interval(statistic) -> tuple[float, float] | None:
        return cluster_bootstrap(takes, sums, statistic, config.bootstrap_resamples, config.seed, config.level)

    def safe(num: float, den: float) -> float | None:
        return num / den if den > 0 else None

    stats = {
        "prediction": {"div": safe(total["div"], total["frames"]), "ba": safe(total["ba"], total["ba_w"]),
                       "jerk": safe(total["jerk"], total["pairs"])},
        "reference": {"div": safe(total["ref_div"], total["frames"]), "ba": safe(total["ref_ba"], total["ba_w"]),
                      "jerk": safe(total["ref_jerk"], total["pairs"])},
    }

    def gap(key: str, stat: str, num: str, ref: str, den: str, parameters: dict, unit_n: np.ndarray) -> dict:
        p, r = stats["prediction"][stat], stats["reference"][stat]
        value = None if p is None or r is None else abs(p - r)
        note = None if value is not None else "no clip where both prediction and reference are defined"
        return _metric(key, value, interval(_gap(num, ref, den)) if value is not None else None, method,
                       int(np.count_nonzero(unit_n)), parameters, note=note)

    bodies = {"bodies": "all 30 G1 bodies", "positions": "fixed base (root at the origin, unrotated)"}
    metrics = {
        "delta_div": gap("delta_div", "div", "div", "ref_div", "frames",
                         {**bodies, "distance": "L1 over 90 coordinates, m", "weighting": "frames"}, frames),
        "delta_ba": gap("delta_ba", "ba", "ba", "ref_ba", "ba_w",
                        {**asdict(config.beat), "onsets": "librosa.onset.onset_detect on the reference audio",
                         "normaliser": "training-split mean speed per body",
                         "mean_speed_m_s": [round(float(v), 6) for v in mean_speed], "weighting": "trimmed frames"},
                        ba_w),
        "delta_jerk": gap("delta_jerk", "jerk", "jerk", "ref_jerk", "pairs",
                          {"bodies": "all 30 G1 bodies", "positions": "reconstructed world motion",
                           "difference": "third finite difference x fps^3", "weighting": "valid frame-body pairs"},
                          sums["pairs"]),
        "foot_error": _metric("foot_error", safe(total["foot"], total["frames"]), interval(_ratio("foot", "frames")),
                              method, len(rows), {"sole_points": "14 per foot on the ankle-roll collision capsules",
                                                  "ground": "z = 0",
                                                  "distance": "|lowest sole point z|, mean over frames"}),
        "contact_sliding": _metric(
            "contact_sliding", safe(total["slide"], total["slide_n"]),
            interval(_ratio("slide", "slide_n")) if total["slide_n"] > 0 else None, method, int(total["slide_n"]),
            {**asdict(config.contact), "value": "max horizontal sole speed per contact interval, mean over intervals"},
            note=None if total["slide_n"] > 0 else "no contact interval detected"),
    }
    return metrics, stats


def _fgd(encoder: Any, predictions: list[RobotMotion], references: list[RobotMotion], fixed_predictions: list,
         fixed_references: list, config: ScoreConfig, robot: G1) -> dict:
    record = encoder.record()
    window, hop = record["window_frames"], record["hop_frames"]
    counts = np.array([num_windows(m.num_frames, window, hop) for m in predictions])
    parameters = {"encoder_sha256": record["sha256"], "window_frames": window, "hop_frames": hop,
                  "latent_dim": record["latent_dim"], "epsilon": 1e-6, "pooling": "all windows of all clips",
                  "subset_fraction": config.fgd_subset_fraction, "subset_repeats": config.fgd_subset_repeats}
    if counts.sum() < 2:
        return _metric("fgd", None, None, None, int(counts.sum()), parameters,
                       note=f"fewer than 2 windows of {window} frames")
    pred_features = encoder.features(predictions, robot, positions=fixed_predictions)
    ref_features = encoder.features(references, robot, positions=fixed_references)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    value = frechet_distance(*gaussian(ref_features), *gaussian(pred_features))
    with_windows = np.flatnonzero(counts > 0)

    def on_subset(chosen: np.ndarray) -> float:
        rows = np.concatenate([np.arange(bounds[i], bounds[i + 1]) for i in with_windows[chosen]])
        if rows.size < 2:
            return float("nan")
        return frechet_distance(*gaussian(ref_features[rows]), *gaussian(pred_features[rows]))

    size = max(2, int(round(config.fgd_subset_fraction * with_windows.size)))
    interval = subset_interval(with_windows.size, on_subset, size, config.fgd_subset_repeats, config.seed,
                               config.level)
    method = (f"repeated fixed-size subsets: {config.fgd_subset_repeats} draws of {size} of {with_windows.size} clips "
              f"without replacement, seed {config.seed}, percentile {int(config.level * 100)}%")
    return _metric("fgd", value, interval, method, int(counts.sum()), parameters)


def _mm(values: list[float], takes: np.ndarray, config: ScoreConfig, k_total: int) -> dict:
    parameters = {"samples": config.mm_samples, "pairs": config.mm_samples * (config.mm_samples - 1) // 2,
                  "distance": "mean over frames of L1 over 90 fixed-base coordinates, m",
                  "aggregation": "mean over inputs"}
    if not values:
        return _metric("mm", None, None, None, 0, parameters,
                       note=f"needs {config.mm_samples} samples per input; the submission has {k_total}")
    ones = np.ones(len(values))
    interval = cluster_bootstrap(takes, {"mm": np.asarray(values), "n": ones}, _ratio("mm", "n"),
                                 config.bootstrap_resamples, config.seed, config.level)
    method = f"cluster bootstrap over takes, {config.bootstrap_resamples} resamples, seed {config.seed}"
    return _metric("mm", float(np.mean(values)), interval, method, len(values), parameters)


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
            entry_id: str | None, kind: str, clip_ids: list[str], rows: list[ClipScores], retargeter: Any,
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
                    "clip_ids_sha256": hashlib.sha256("\n".join(split_ids).encode()).hexdigest(),
                    "clips_in_split": len(split_ids), "frames_in_split": int(frames_in_split)},
        "encoder": encoder.record(),
        "coverage": {"clips_scored": len(clip_ids), "clips_in_split": len(split_ids),
                     "frames_scored": int(sum(r.frames for r in rows)),
                     "fraction": len(clip_ids) / len(split_ids), "complete": len(clip_ids) == len(split_ids)},
        "metrics": metrics,
        "statistics": statistics,
        "code": _code_record(),
    }
