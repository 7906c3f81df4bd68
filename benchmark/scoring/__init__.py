"""Scoring submissions (``beat2g1 score``): every metric of the paper with 95% intervals, written as result files.

:func:`prepare_reference` loads a split once; :func:`score_submission` scores one submission folder against it
and returns a :class:`ScoreResult`; :func:`write_result` writes ``NAME.json`` + ``NAME.clips.parquet``;
:func:`score_to_file` does all of it, previews included.  Metrics are declared once each
(:class:`Metric`, :data:`METRIC_SET`); :func:`register_metric` adds one.
The protocol is in :mod:`benchmark.scoring.score`.
"""

from benchmark.scoring.aggregation import DatasetLevel, Gap, Measured, ScoringRun, WeightedMean
from benchmark.scoring.clip_scores import ClipInput
from benchmark.scoring.declaration import Metric, MetricGroup, MetricRegistry, PerClipPlot, display_unit
from benchmark.scoring.intervals import cluster_bootstrap, cluster_weights, percentile_interval, subset_interval
from benchmark.scoring.metric_set import BENCHMARK_VERSION, METRIC_SET, register_metric, unregister_metric
from benchmark.scoring.previews import PreviewConfig, pick_preview_clips, render_preview
from benchmark.scoring.result import (
    PER_CLIP_SUFFIX,
    PREVIEWS_SUFFIX,
    format_value,
    read_result,
    result_paths,
    results_table,
    write_result,
)
from benchmark.scoring.run import score_to_file
from benchmark.scoring.score import (
    ReferenceData,
    ScoreConfig,
    ScoreError,
    ScoreResult,
    entry_slug,
    prepare_reference,
    score_submission,
    submission_sha256,
)

__all__ = [
    "BENCHMARK_VERSION", "METRIC_SET", "PER_CLIP_SUFFIX", "PREVIEWS_SUFFIX", "ClipInput", "DatasetLevel", "Gap",
    "Measured", "Metric", "MetricGroup", "MetricRegistry", "PerClipPlot", "PreviewConfig", "ReferenceData",
    "ScoreConfig", "ScoreError", "ScoreResult", "ScoringRun", "WeightedMean", "cluster_bootstrap", "cluster_weights",
    "display_unit", "entry_slug", "format_value", "percentile_interval", "pick_preview_clips", "prepare_reference",
    "read_result", "register_metric", "render_preview", "result_paths", "results_table", "score_submission",
    "score_to_file", "subset_interval", "submission_sha256", "unregister_metric", "write_result",
]
