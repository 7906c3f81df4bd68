"""Scoring submissions (``beat2g1 score``): every metric of the paper with 95% intervals, written as result files.

:func:`prepare_reference` loads a split once; :func:`score_submission` scores one submission folder against it
and returns a :class:`ScoreResult`; :func:`write_result` writes ``NAME.json`` + ``NAME.clips.parquet``;
:func:`score_to_file` does all of it, previews included.  The protocol is in :mod:`benchmark.scoring.score`.
"""

from benchmark.scoring.intervals import cluster_bootstrap, cluster_weights, percentile_interval, subset_interval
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
    BENCHMARK_VERSION,
    METRICS,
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
    "BENCHMARK_VERSION", "METRICS", "PER_CLIP_SUFFIX", "PREVIEWS_SUFFIX", "PreviewConfig", "ReferenceData",
    "ScoreConfig", "ScoreError", "ScoreResult", "cluster_bootstrap", "cluster_weights", "entry_slug",
    "format_value", "percentile_interval", "pick_preview_clips", "prepare_reference", "read_result",
    "render_preview", "result_paths", "results_table", "score_submission", "score_to_file", "subset_interval",
    "submission_sha256", "write_result",
]
