"""The paper's nine metrics (Table I of ECHO-G), declared once each, and the registry scoring reads.

:data:`METRIC_SET` holds them in the paper's column order; :func:`register_metric` is the public extension
point (a registered metric is scored, written to result files, accepted by the result schema and shown on
the leaderboard and in the terminal table).  Definitions: ``shared/notes/metrics.md`` §1.

Units follow the definitions: Div and MM are L1 distances between fixed-base body positions in metres
(summed over the 90 coordinates, averaged over frames), so ΔDiv and MM are in ``m``; BA is a score in
[0, 1] and FGD a distance between latent features, both dimensionless.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from benchmark.fgd.features import num_windows
from benchmark.metrics import (
    EPSILON,
    beat_alignment,
    contact_sliding_and_intervals,
    diversity,
    foot_ground_error,
    frechet_distance,
    gaussian,
    mean_jerk,
)
from benchmark.scoring.aggregation import DatasetLevel, Gap, Measured, ScoringRun, WeightedMean
from benchmark.scoring.clip_scores import ClipInput, clip_multimodality
from benchmark.scoring.declaration import Metric, MetricGroup, MetricRegistry
from benchmark.scoring.intervals import subset_interval

MIB_TO_MB = 2**20 / 1e6

GROUPS = (MetricGroup("co-speech", "Co-speech characteristics"), MetricGroup("robot", "Robot motion quality"),
          MetricGroup("efficiency", "Efficiency"))

_FIXED_BASE = {"bodies": "all 30 G1 bodies", "positions": "fixed base (root at the origin, unrotated)"}


# --- FGD ----------------------------------------------------------------------------------------------------

def _fgd(run: ScoringRun) -> Measured:
    config, record = run.config, run.encoder.record()
    window, hop = record["window_frames"], record["hop_frames"]
    predictions = [clip.prediction for clip in run.clips]
    counts = np.array([num_windows(m.num_frames, window, hop) for m in predictions])
    parameters = {"encoder_sha256": record["sha256"], "window_frames": window, "hop_frames": hop,
                  "latent_dim": record["latent_dim"], "epsilon": EPSILON, "pooling": "all windows of all clips",
                  "subset_fraction": config.fgd_subset_fraction, "subset_repeats": config.fgd_subset_repeats}
    if counts.sum() < 2:
        return Measured(None, n=int(counts.sum()), parameters=parameters,
                        note=f"fewer than 2 windows of {window} frames")
    pred_features = run.encoder.features(predictions, run.robot, positions=[c.fixed_prediction for c in run.clips])
    ref_features = run.encoder.features([c.reference for c in run.clips], run.robot,
                                        positions=[c.fixed_reference for c in run.clips])
    bounds = np.concatenate([[0], np.cumsum(counts)])
    value = frechet_distance(*gaussian(ref_features), *gaussian(pred_features), epsilon=EPSILON)
    with_windows = np.flatnonzero(counts > 0)

    def on_subset(chosen: np.ndarray) -> float:
        rows = np.concatenate([np.arange(bounds[i], bounds[i + 1]) for i in with_windows[chosen]])
        if rows.size < 2:
            return float("nan")
        return frechet_distance(*gaussian(ref_features[rows]), *gaussian(pred_features[rows]), epsilon=EPSILON)

    size = max(2, int(round(config.fgd_subset_fraction * with_windows.size)))
    interval = subset_interval(with_windows.size, on_subset, size, config.fgd_subset_repeats, config.seed,
                               config.level)
    method = (f"repeated fixed-size subsets: {config.fgd_subset_repeats} draws of {size} of {with_windows.size} clips "
              f"without replacement, seed {config.seed}, percentile {int(config.level * 100)}%")
    return Measured(value, interval, method, int(counts.sum()), parameters)


# --- per-clip statistics ------------------------------------------------------------------------------------

def _div(clip: ClipInput) -> dict[str, float]:
    return {"div": diversity(clip.fixed_prediction), "ref_div": diversity(clip.fixed_reference)}


def _mm(clip: ClipInput) -> dict[str, float]:
    samples = clip.samples()
    return {"mm": clip_multimodality(samples, clip.robot) if samples is not None else float("nan")}


def _ba(clip: ClipInput) -> dict[str, float]:
    upper, trim = clip.upper_body, int(round(clip.beat.trim_s * clip.fps))
    return {"ba": beat_alignment(clip.onsets, clip.fixed_prediction[:, upper], clip.fps, clip.mean_speed, clip.beat),
            "ref_ba": beat_alignment(clip.onsets, clip.fixed_reference[:, upper], clip.reference.fps,
                                     clip.mean_speed, clip.beat),
            "ba_frames": max(clip.frames - 2 * trim, 0)}


def _jerk(clip: ClipInput) -> dict[str, float]:
    pred, ref = clip.world_prediction.positions, clip.world_reference.positions
    return {"jerk": mean_jerk(pred, clip.fps), "ref_jerk": mean_jerk(ref, clip.reference.fps),
            "jerk_pairs": max(clip.frames - 3, 0) * pred.shape[1]}


def _foot(clip: ClipInput) -> dict[str, float]:
    return {"foot_error": foot_ground_error(clip.world_prediction.sole_points)}


def _slide(clip: ClipInput) -> dict[str, float]:
    value, intervals = contact_sliding_and_intervals(clip.world_prediction.sole_points, clip.fps, clip.contact)
    return {"contact_sliding": value, "contact_intervals": intervals}


# --- efficiency ---------------------------------------------------------------------------------------------

def _efficiency(measured_field: str, runtime_field: str, scale: float):
    """Efficiency from a ``beat2g1 timed-run`` record's ``measured_field`` (one run), else the submission's
    self-reported ``runtime.<runtime_field>``; both multiplied by ``scale`` (MiB -> MB for RAM)."""

    def score(run: ScoringRun) -> Measured:
        measured, submission = run.efficiency, run.submission
        if measured is not None and measured.get(measured_field) is not None:
            parameters = {"command": list(measured.get("command", [])), "config": measured.get("config", {}),
                          "output_frames": measured.get("output_frames")}
            return Measured(float(measured[measured_field]) * scale, None, None, 1, parameters, "measured",
                            "beat2g1 timed-run, one run")
        runtime = submission.info.runtime
        reported = None if runtime is None else getattr(runtime, runtime_field)
        if reported is not None:
            return Measured(reported * scale, None, None, None, {"hardware": submission.info.hardware},
                            "self-reported", "copied from submission.json, not measured by the benchmark")
        return Measured(None, note="not measured: run the method under `beat2g1 timed-run` and pass --efficiency")

    return score


def _parameters(**constant: Any):
    return lambda run: constant


METRIC_SET = MetricRegistry(GROUPS)
#: The public extension point: ``register_metric(Metric(...))`` adds a metric after the registered ones.
register_metric = METRIC_SET.register
unregister_metric = METRIC_SET.unregister

for _metric in (
    Metric("fgd", "FGD", "co-speech", "lower", "", 3,
           "Fréchet distance between Gaussians fitted to the FGD encoder's features of every window of the "
           "predictions and of the references (squared latent units, dimensionless)",
           DatasetLevel(_fgd, "repeated fixed-size clip subsets")),
    Metric("delta_div", "ΔDiv", "co-speech", "lower", "m", 3,
           "absolute gap between the frame-weighted L1 diversity (m) of the predictions and of the references, "
           "fixed-base positions of all 30 bodies",
           Gap("div", "ref_div", "frames", "div",
               parameters=_parameters(**_FIXED_BASE, distance="L1 over 90 coordinates, m", weighting="frames")),
           _div),
    Metric("mm", "MM", "co-speech", "higher", "m", 3,
           "mean pairwise L1 distance (m) among the first 20 samples of each input, fixed-base positions, "
           "mean over inputs",
           WeightedMean("mm", empty_note="needs {mm_samples} samples per input; the submission has "
                                         "{samples_per_input}",
                        parameters=lambda run: {
                            "samples": run.config.mm_samples,
                            "pairs": run.config.mm_samples * (run.config.mm_samples - 1) // 2,
                            "distance": "mean over frames of L1 over 90 fixed-base coordinates, m",
                            "aggregation": "mean over inputs"}),
           _mm, multi_sample=True),
    Metric("delta_ba", "ΔBA", "co-speech", "lower", "", 3,
           "absolute gap between the prediction's and the reference's beat alignment (score in [0, 1]), "
           "weighted by trimmed frames",
           Gap("ba", "ref_ba", "ba_frames", "ba", parameters=lambda run: {
               **asdict(run.config.beat), "onsets": "librosa.onset.onset_detect on the reference audio",
               "normaliser": "training-split mean speed per body",
               "mean_speed_m_s": [round(float(v), 6) for v in run.reference.mean_speed],
               "weighting": "trimmed frames"}),
           _ba),
    Metric("delta_jerk", "ΔJerk", "robot", "lower", "m/s^3", 3,
           "absolute gap between the mean jerk magnitude (m/s^3) of the predictions and of the references over "
           "valid frame-body pairs, world positions",
           Gap("jerk", "ref_jerk", "jerk_pairs", "jerk", parameters=_parameters(
               bodies="all 30 G1 bodies", positions="reconstructed world motion",
               difference="third finite difference x fps^3", weighting="valid frame-body pairs")),
           _jerk),
    Metric("foot_error", "Foot Err.", "robot", "lower", "m", 3,
           "frame-weighted mean |height| (m) of the lowest sole point above the ground plane z = 0",
           WeightedMean("foot_error", "frames", parameters=_parameters(
               sole_points="14 per foot on the ankle-roll collision capsules", ground="z = 0",
               distance="|lowest sole point z|, mean over frames")),
           _foot),
    Metric("contact_sliding", "C-Slide", "robot", "lower", "m/s", 3,
           "the largest horizontal sole-point speed (m/s) of each detected contact interval, mean over intervals",
           WeightedMean("contact_sliding", "contact_intervals", counts="weight",
                        empty_note="no contact interval detected", parameters=lambda run: {
                            **asdict(run.config.contact),
                            "value": "max horizontal sole speed per contact interval, mean over intervals"}),
           _slide),
    Metric("ms_per_frame", "ms/frame", "efficiency", "lower", "ms/frame", 2,
           "end-to-end inference time per output frame (ms), batch size one, after warm-up",
           DatasetLevel(_efficiency("ms_per_frame", "ms_per_frame", 1.0))),
    Metric("peak_ram_delta_mb", "Peak RAM Δ", "efficiency", "lower", "MB", 0,
           "peak system-memory use during the request window above the idle baseline (MB = 10^6 bytes)",
           DatasetLevel(_efficiency("peak_used_increase_mib", "peak_ram_mib", MIB_TO_MB))),
):
    register_metric(_metric)
