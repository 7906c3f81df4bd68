"""The paper's nine metrics (Table I of ECHO-G) and two physical-feasibility metrics, declared once each, and the
registry scoring reads.

:data:`METRIC_SET` holds the paper's in its column order, then the group "Physical feasibility" (benchmark
v2, beside the paper's columns, which are unchanged): the share of frames whose zero-moment point is outside
the support polygon of the feet in contact, and the share of frames where some joint needs more torque or
speed than its motor gives (:mod:`beat2g1.dynamics`, ``shared/notes/physical-feasibility.md``); each is a
frame-weighted share with its cluster-bootstrap interval, the reference's share recorded beside it in the
result's ``statistics``.  :func:`register_metric` is the public extension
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

from beat2g1.dynamics import PhysicalSeries
from benchmark.metrics import (
    EPSILON,
    TRIM_POLICY,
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
from benchmark.scoring.declaration import Metric, MetricGroup, MetricRegistry, PerClipPlot
from benchmark.scoring.intervals import subset_interval

MIB_TO_MB = 2**20 / 1e6

#: The group of the efficiency figures: measured by ``beat2g1 timed-run`` or self-reported, never re-computed.
EFFICIENCY_GROUP = "efficiency"
GROUPS = (MetricGroup(key="co-speech", title="Co-speech characteristics"),
          MetricGroup(key="robot", title="Robot motion quality"), MetricGroup(key=EFFICIENCY_GROUP, title="Efficiency"),
          MetricGroup(key="physical", title="Physical feasibility"))

_FIXED_BASE = {"bodies": "all 30 G1 bodies", "positions": "fixed base (root at the origin, unrotated)"}


# --- FGD ----------------------------------------------------------------------------------------------------

def _fgd(run: ScoringRun) -> Measured:
    config, record, latents = run.config, run.encoder.record(), run.latents
    window, hop = record["window_frames"], record["hop_frames"]
    counts = latents.windows
    parameters = {"encoder_sha256": record["sha256"], "window_frames": window, "hop_frames": hop,
                  "latent_dim": record["latent_dim"], "epsilon": EPSILON, "pooling": "all windows of all clips",
                  "subset_fraction": config.fgd_subset_fraction, "subset_repeats": config.fgd_subset_repeats}
    if counts.sum() < 2:
        return Measured(None, n=int(counts.sum()), parameters=parameters,
                        note=f"fewer than 2 windows of {window} frames")
    pred_features, ref_features = latents.prediction, latents.reference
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
    upper, trim = clip.upper_body, clip.beat.trim_frames(clip.fps)
    return {"ba": beat_alignment(clip.onsets, clip.fixed_prediction[:, upper], clip.fps, clip.mean_speed, clip.beat),
            "ref_ba": beat_alignment(clip.onsets, clip.fixed_reference[:, upper], clip.reference.fps,
                                     clip.mean_speed, clip.beat),
            "ba_frames": max(clip.frames - 2 * trim, 0)}


def _ba_exclusion(run: ScoringRun) -> dict[str, Any]:
    """Scored frames BA leaves out: the trimmed ends of every clip, and every frame of a clip without a BA
    (shorter than the minimum length, or no onset in its window) on either side."""
    frames, used = run.columns["frames"], run.columns["ba_frames"]
    valid = np.isfinite(run.columns["ba"]) & np.isfinite(run.columns["ref_ba"])
    total = int(frames.sum())
    excluded = total - int(np.where(valid, used, 0).sum())
    fps = run.clips[0].fps if run.clips else 30.0
    return {"trim_policy": TRIM_POLICY, "min_frames": run.config.beat.min_frames(fps),
            "frames_scored": total, "frames_excluded": excluded,
            "share_excluded": round(excluded / total, 6) if total else None,
            "clips_without_ba": int(np.count_nonzero(~valid)),
            "clips_shorter_than_min": int(np.count_nonzero(frames < run.config.beat.min_frames(fps)))}


def _ba_parameters(run: ScoringRun) -> dict[str, Any]:
    return {**asdict(run.config.beat),
            "onsets": "librosa.onset.onset_detect on the reference audio cut to each clip's BA window "
                      "[trim_s, T/fps - trim_s)",
            "normaliser": "training-split mean speed per body",
            "mean_speed_m_s": [round(float(v), 6) for v in run.reference.mean_speed],
            "weighting": "trimmed frames", **_ba_exclusion(run)}


def _ba_note(run: ScoringRun) -> str:
    e = _ba_exclusion(run)
    share = 100.0 * (e["share_excluded"] or 0.0)
    return (f"BA leaves out {e['frames_excluded']} of {e['frames_scored']} scored frames ({share:.1f}%): "
            f"{run.config.beat.trim_s:g} s at each end of every clip ({e['trim_policy']}), and "
            f"{e['clips_without_ba']} clips without a BA ({e['clips_shorter_than_min']} shorter than "
            f"{e['min_frames']} frames)")


def _jerk(clip: ClipInput) -> dict[str, float]:
    pred, ref = clip.world_prediction.positions, clip.world_reference.positions
    return {"jerk": mean_jerk(pred, clip.fps), "ref_jerk": mean_jerk(ref, clip.reference.fps),
            "jerk_pairs": max(clip.frames - 3, 0) * pred.shape[1]}


def _foot(clip: ClipInput) -> dict[str, float]:
    return {"foot_error": foot_ground_error(clip.world_prediction.sole_points)}


def _slide(clip: ClipInput) -> dict[str, float]:
    value, intervals = contact_sliding_and_intervals(clip.world_prediction.sole_points, clip.fps, clip.contact)
    return {"contact_sliding": value, "contact_intervals": intervals}


# --- physical feasibility ---------------------------------------------------------------------------------

def _frame_share(flags: np.ndarray, defined: np.ndarray) -> float:
    count = int(np.count_nonzero(defined))
    return float(np.count_nonzero(flags & defined)) / count if count else float("nan")


def _zmp_outside(series: PhysicalSeries) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: ZMP outside the support polygon (margin < 0; no support or a pulling floor is -inf, so
    outside), and whether the margin is defined (not NaN)."""
    margin = np.asarray(series.zmp_margin_m, dtype=np.float64)
    return margin < 0.0, ~np.isnan(margin)


def _over_limit(series: PhysicalSeries) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: some joint above its motor's torque or speed limit (ratio > 1), and whether every ratio of
    the frame is finite (a joint without a motor in the table, NaN throughout, is left out of both)."""
    ratios = np.concatenate([np.asarray(series.torque_ratio, np.float64),
                             np.asarray(series.velocity_ratio, np.float64)], axis=1)
    ratios = ratios[:, ~np.all(np.isnan(ratios), axis=0)]
    return np.any(ratios > 1.0, axis=1), np.all(np.isfinite(ratios), axis=1)


def _physical(flag, name: str, weight: str):
    """Per-clip share of frames flagged by ``flag`` for prediction and reference, over the frames where both
    are defined (their count is the weight)."""

    def per_clip(clip: ClipInput) -> dict[str, float]:
        pred, pred_defined = flag(clip.physical_prediction)
        ref, ref_defined = flag(clip.physical_reference)
        defined = pred_defined & ref_defined
        return {name: _frame_share(pred, defined), f"ref_{name}": _frame_share(ref, defined),
                weight: int(np.count_nonzero(defined))}

    return per_clip


def _dynamics_parameters(value: str):
    return lambda run: {**run.config.dynamics.to_dict(), "value": value, "weighting": "frames defined in both"}


# --- efficiency ---------------------------------------------------------------------------------------------

#: What a measured efficiency figure records of the ``beat2g1 timed-run`` record it was read from (its parameters);
#: a figure without them is the submission's own, ``self-reported`` (:mod:`benchmark.scoring.recheck`).
TIMED_RUN_FIELDS = ("command", "config", "output_frames")


def _efficiency(measured_field: str, runtime_field: str, scale: float):
    """Efficiency from a ``beat2g1 timed-run`` record's ``measured_field`` (one run), else the submission's
    self-reported ``runtime.<runtime_field>``; both multiplied by ``scale`` (MiB -> MB for RAM)."""
    empty = {"command": [], "config": {}, "output_frames": None}

    def score(run: ScoringRun) -> Measured:
        measured, submission = run.efficiency, run.submission
        if measured is not None and measured.get(measured_field) is not None:
            parameters = {name: measured.get(name, empty[name]) for name in TIMED_RUN_FIELDS}
            parameters["command"] = list(parameters["command"])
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


#: The benchmark version the declarations below make up (recorded in every result file).  1: the paper's metrics;
#: 2: the physical-feasibility metrics, and BA onsets detected on the trimmed audio (BA version 2).  A new metric
#: raises it and declares ``since`` = the new version, so that result files of earlier versions still validate.
BENCHMARK_VERSION = 2

METRIC_SET = MetricRegistry(GROUPS, version=BENCHMARK_VERSION)
#: The public extension point: ``register_metric(Metric(...))`` adds a metric after the registered ones.
register_metric = METRIC_SET.register
unregister_metric = METRIC_SET.unregister

for _metric in (
    Metric(key="fgd", label="FGD", group="co-speech", direction="lower", unit="", decimals=3, since=1,
           description="Fréchet distance between Gaussians fitted to the FGD encoder's features of every window of "
                       "the predictions and of the references (squared latent units, dimensionless)",
           aggregate=DatasetLevel(function=_fgd, interval="repeated fixed-size clip subsets")),
    Metric(key="delta_div", label="ΔDiv", group="co-speech", direction="lower", unit="m", decimals=3, since=1,
           description="absolute gap between the frame-weighted L1 diversity (m) of the predictions and of the "
                       "references, fixed-base positions of all 30 bodies",
           aggregate=Gap(prediction="div", reference="ref_div", weight="frames", statistic="div",
                         parameters=_parameters(**_FIXED_BASE, distance="L1 over 90 coordinates, m",
                                                weighting="frames")),
           per_clip=_div, plot=PerClipPlot(title="Diversity per clip (ΔDiv is the gap of the means)", axis="Div")),
    Metric(key="mm", label="MM", group="co-speech", direction="higher", unit="m", decimals=3, since=1,
           description="mean pairwise L1 distance (m) among the first 20 samples of each input, fixed-base "
                       "positions, mean over inputs",
           aggregate=WeightedMean(value="mm", empty_note="needs {mm_samples} samples per input; the submission has "
                                                         "{samples_per_input}",
                                  parameters=lambda run: {
                                      "samples": run.config.mm_samples,
                                      "pairs": run.config.mm_samples * (run.config.mm_samples - 1) // 2,
                                      "distance": "mean over frames of L1 over 90 fixed-base coordinates, m",
                                      "aggregation": "mean over inputs"}),
           per_clip=_mm, multi_sample=True, plot=PerClipPlot(title="Multimodality per clip", axis="MM")),
    Metric(key="delta_ba", label="ΔBA", group="co-speech", direction="lower", unit="", decimals=3, since=1,
           description="absolute gap between the prediction's and the reference's beat alignment (score in [0, 1]), "
                       "weighted by trimmed frames",
           aggregate=Gap(prediction="ba", reference="ref_ba", weight="ba_frames", statistic="ba",
                         parameters=_ba_parameters, note=_ba_note),
           per_clip=_ba, plot=PerClipPlot(title="Beat alignment per clip (ΔBA is the gap)", axis="BA")),
    Metric(key="delta_jerk", label="ΔJerk", group="robot", direction="lower", unit="m/s^3", decimals=3, since=1,
           description="absolute gap between the mean jerk magnitude (m/s^3) of the predictions and of the "
                       "references over valid frame-body pairs, world positions",
           aggregate=Gap(prediction="jerk", reference="ref_jerk", weight="jerk_pairs", statistic="jerk",
                         parameters=_parameters(bodies="all 30 G1 bodies", positions="reconstructed world motion",
                                                difference="third finite difference x fps^3",
                                                weighting="valid frame-body pairs")),
           per_clip=_jerk, plot=PerClipPlot(title="Mean jerk per clip (ΔJerk is the gap)", axis="jerk ({unit})")),
    Metric(key="foot_error", label="Foot Err.", group="robot", direction="lower", unit="m", decimals=3, since=1,
           description="frame-weighted mean |height| (m) of the lowest sole point above the ground plane z = 0",
           aggregate=WeightedMean(value="foot_error", weight="frames",
                                  parameters=_parameters(sole_points="14 per foot on the ankle-roll collision capsules",
                                                         ground="z = 0",
                                                         distance="|lowest sole point z|, mean over frames")),
           per_clip=_foot, plot=PerClipPlot(title="Foot-ground error per clip", axis="{unit}")),
    Metric(key="contact_sliding", label="C-Slide", group="robot", direction="lower", unit="m/s", decimals=3, since=1,
           description="the largest horizontal sole-point speed (m/s) of each detected contact interval, mean over "
                       "intervals",
           aggregate=WeightedMean(value="contact_sliding", weight="contact_intervals", counts="weight",
                                  empty_note="no contact interval detected", parameters=lambda run: {
                                      **asdict(run.config.contact),
                                      "value": "max horizontal sole speed per contact interval, mean over intervals"}),
           per_clip=_slide, plot=PerClipPlot(title="Contact sliding per clip", axis="{unit}")),
    Metric(key="ms_per_frame", label="ms/frame", group=EFFICIENCY_GROUP, direction="lower", unit="ms/frame", decimals=2,
           since=1, description="end-to-end inference time per output frame (ms), batch size one, after warm-up",
           aggregate=DatasetLevel(function=_efficiency("ms_per_frame", "ms_per_frame", 1.0))),
    Metric(key="peak_ram_delta_mb", label="Peak RAM Δ", group=EFFICIENCY_GROUP, direction="lower", unit="MB",
           decimals=0, since=1,
           description="peak system-memory use during the request window above the idle baseline (MB = 10^6 bytes)",
           aggregate=DatasetLevel(function=_efficiency("peak_used_increase_mib", "peak_ram_mib", MIB_TO_MB))),
    Metric(key="zmp_outside", label="ZMP out", group="physical", direction="lower", unit="", decimals=3, since=2,
           description="share of frames (0-1) whose zero-moment point (from inverse dynamics of the floating base) is "
                       "outside the support polygon of the feet in contact, no support counted as outside; "
                       "frame-weighted",
           aggregate=WeightedMean(value="zmp_outside", weight="zmp_frames", reference="ref_zmp_outside",
                                  statistic="zmp_outside",
                                  parameters=_dynamics_parameters("share of frames with ZMP margin < 0")),
           per_clip=_physical(_zmp_outside, "zmp_outside", "zmp_frames"),
           plot=PerClipPlot(title="Share of frames with the ZMP outside the support polygon, per clip",
                            axis="share of frames")),
    Metric(key="over_limit", label="Over limit", group="physical", direction="lower", unit="", decimals=3, since=2,
           description="share of frames (0-1) where some joint needs more torque (contact wrenches split between the "
                       "feet) or more speed than its G1 motor's limit; frame-weighted",
           aggregate=WeightedMean(value="over_limit", weight="limit_frames", reference="ref_over_limit",
                                  statistic="over_limit",
                                  parameters=_dynamics_parameters("share of frames with max_j |tau|/tau_max > 1 or "
                                                                  "max_j |v|/v_max > 1")),
           per_clip=_physical(_over_limit, "over_limit", "limit_frames"),
           plot=PerClipPlot(title="Share of frames over a torque or speed limit, per clip", axis="share of frames")),
):
    register_metric(_metric)
