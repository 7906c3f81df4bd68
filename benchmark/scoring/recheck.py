"""A result file checked against what only the benchmark knows: its per-clip file, the release, its encoder.

What ``beat2g1 leaderboard check`` asks of the benchmark for each result file (the leaderboard reads files only and
checks their schema, paths and strings itself):

* **aggregate**: every registered per-clip metric's value, interval, ``n`` and interval method, and the recorded
  prediction/reference means (``statistics``), recomputed from the per-clip Parquet with the bootstrap the result
  records (:meth:`~benchmark.scoring.aggregation.ClusterBootstrap.from_method`: resamples, seed, level), equal to
  the JSON's within :data:`RELATIVE_TOLERANCE`;
* **self-reported**: a per-clip metric is computed by the benchmark, so its source is ``measured``; a measured
  efficiency figure carries the ``beat2g1 timed-run`` record it was read from (:data:`TIMED_RUN_FIELDS`), anything
  else is the submission's own figure and says ``self-reported``;
* **encoder**: the result's FGD encoder is the release's official file (``manifest.json``'s ``fgd_encoder``, or the
  ``--encoder`` file's sha256);
* **dataset**: the result names the release's manifest sha256, its split, the split's clip-list sha256 and size, and
  scored only clips of that split.

Each problem is a :class:`ResultProblem` (kind, dotted field, what is wrong and the fix).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from beat2g1.dataset import MANIFEST_NAME, open_dataset
from beat2g1.hashing import file_sha256
from benchmark.fgd.official import OFFICIAL_ENCODER_KEY, official_encoder_sha256
from benchmark.scoring.aggregation import ClusterBootstrap, Measured, recorded_statistic
from benchmark.scoring.metric_set import EFFICIENCY_GROUP, METRIC_SET, TIMED_RUN_FIELDS
from benchmark.scoring.score import ScoreConfig, ScoreError, clip_ids_sha256

#: Recomputed numbers equal the recorded ones within this relative difference: the same code on the same columns
#: gives the same bits, another CPU's BLAS may sum the bootstrap's matrix product in another order (last bits).
RELATIVE_TOLERANCE = 1e-9

AGGREGATE, SELF_REPORTED, ENCODER, DATASET = "aggregate", "self-reported", "encoder", "dataset"


@dataclass(frozen=True)
class ResultProblem:
    """One problem of a result file: its kind (``aggregate``, ``self-reported``, ``encoder``, ``dataset``), the
    dotted field of the result JSON it concerns, and what is wrong with the fix."""

    kind: str
    field: str
    message: str


@dataclass(frozen=True)
class Release:
    """What a result is checked against: the release's manifest sha256 and clip ids per split (None: no dataset
    given), and the official encoder's sha256 (``fgd_encoder`` of ``manifest.json``, or the ``--encoder`` file's;
    None: neither names one) with where it was read (``official_source``)."""

    manifest_sha256: str | None = None
    splits: Mapping[str, tuple[str, ...]] | None = None
    root: Path | None = None
    official_encoder: str | None = None
    official_source: str | None = None


def open_release(dataset: str | os.PathLike[str] | None = None,
                 encoder: str | os.PathLike[str] | None = None) -> Release:
    """The :class:`Release` of a dataset folder and/or an encoder file.

    Raises:
        DatasetError: ``dataset`` is not a readable dataset (the message names the file).
        ScoreError: ``encoder`` is missing, or is not the file the dataset's manifest names as official.
    """
    encoder_sha = None
    if encoder is not None:
        if not Path(encoder).is_file():
            raise ScoreError(f"{encoder}: no such encoder file (--encoder); pass the release's official "
                             "fgd_encoder.safetensors")
        encoder_sha = file_sha256(encoder)
    if dataset is None:
        return Release(official_encoder=encoder_sha, official_source=None if encoder is None else str(encoder))
    opened = open_dataset(dataset)
    official = official_encoder_sha256(dataset)
    manifest = Path(dataset) / MANIFEST_NAME
    if official is not None and encoder_sha is not None and encoder_sha != official:
        raise ScoreError(f"{encoder}: sha256 {encoder_sha[:12]} is not the official encoder of {manifest} (field "
                         f"{OFFICIAL_ENCODER_KEY!r}: {official[:12]}); pass the release's own file or leave --encoder "
                         "out")
    splits = {name: opened.split(name).clip_ids for name in opened.splits}
    source = f"{manifest} (field {OFFICIAL_ENCODER_KEY!r})" if official else (None if encoder is None else str(encoder))
    return Release(opened.manifest_sha256, splits, opened.root, official or encoder_sha, source)


def _close(a: Any, b: Any) -> bool:
    """Whether two recorded numbers (or lists of them, or None) agree within :data:`RELATIVE_TOLERANCE`."""
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, list | tuple) or isinstance(b, list | tuple):
        return (isinstance(a, list | tuple) and isinstance(b, list | tuple) and len(a) == len(b)
                and all(_close(x, y) for x, y in zip(a, b, strict=True)))
    return math.isclose(float(a), float(b), rel_tol=RELATIVE_TOLERANCE, abs_tol=1e-12)


def _columns(table: pa.Table) -> dict[str, np.ndarray]:
    """Every numeric per-clip column as ``(N,)`` float64, as the scorer held them."""
    return {name: table.column(name).to_numpy(zero_copy_only=False).astype(np.float64)
            for name, kind in zip(table.column_names, table.schema.types, strict=True)
            if pa.types.is_integer(kind) or pa.types.is_floating(kind)}


def _recheck_metric(key: str, recorded: Mapping[str, Any], measured: Measured) -> list[ResultProblem]:
    problems = []
    for name in ("value", "interval", "n"):
        found = getattr(measured, name)
        found = list(found) if isinstance(found, tuple) else found
        same = recorded[name] == found if name == "n" else _close(recorded[name], found)
        if not same:
            problems.append(ResultProblem(AGGREGATE, f"metrics.{key}.{name}", f"is {recorded[name]!r}, but the "
                                          f"per-clip file gives {found!r}; score again (`beat2g1 score`) rather than "
                                          "editing the numbers"))
    if measured.value is not None and recorded["interval_method"] != measured.interval_method:
        problems.append(ResultProblem(AGGREGATE, f"metrics.{key}.interval_method",
                                      f"is {recorded['interval_method']!r}, recomputed {measured.interval_method!r}"))
    if recorded["source"] != "measured":
        problems.append(ResultProblem(SELF_REPORTED, f"metrics.{key}.source",
                                      f"is {recorded['source']!r}, but the benchmark computes {key} from the per-clip "
                                      "file: it is 'measured'"))
    return problems


def recheck_aggregates(record: Mapping[str, Any], table: pa.Table) -> list[ResultProblem]:
    """Every per-clip metric of ``record`` recomputed from its per-clip ``table`` (module docstring)."""
    columns, problems = _columns(table), []
    takes = np.asarray(table.column("take").to_pylist()) if "take" in table.column_names else None
    metrics = record["metrics"]
    default = ScoreConfig()
    for metric in METRIC_SET:
        aggregate = metric.aggregate
        needed = (*aggregate.value_columns(), *aggregate.weight_columns())
        if metric.key not in metrics or not aggregate.value_columns():
            continue  # not in this result (an older version), or dataset-level (FGD, efficiency)
        recorded = metrics[metric.key]
        missing = [name for name in needed if name not in columns] + (["take"] if takes is None else [])
        if missing:
            problems.append(ResultProblem(AGGREGATE, f"metrics.{metric.key}", f"the per-clip file lacks column(s) "
                                          f"{', '.join(missing)}; write it with `beat2g1 score`"))
            continue
        method = recorded["interval_method"]
        try:
            bootstrap = (ClusterBootstrap.from_method(method, takes) if method is not None else
                         ClusterBootstrap(takes, default.bootstrap_resamples, default.seed, default.level))
        except ValueError as error:
            problems.append(ResultProblem(AGGREGATE, f"metrics.{metric.key}.interval_method", str(error)))
            continue
        problems += _recheck_metric(metric.key, recorded, aggregate.estimate(columns, bootstrap))
        statistic = recorded_statistic(aggregate)
        if statistic is not None:
            for side, found in zip(("prediction", "reference"), aggregate.statistics(columns), strict=True):
                value = record["statistics"][side].get(statistic)
                if not _close(value, found):
                    problems.append(ResultProblem(AGGREGATE, f"statistics.{side}.{statistic}", f"is {value!r}, the "
                                                  f"per-clip file gives {found!r}"))
    return problems


def recheck_self_reported(record: Mapping[str, Any]) -> list[ResultProblem]:
    """A measured efficiency figure without its ``timed-run`` record is the submission's own: it must say so."""
    problems = []
    for metric in METRIC_SET:
        recorded = record["metrics"].get(metric.key)
        if recorded is None or metric.group != EFFICIENCY_GROUP or recorded["value"] is None:
            continue
        parameters = recorded["parameters"]
        timed = all(name in parameters for name in TIMED_RUN_FIELDS) and bool(parameters["command"])
        if recorded["source"] == "measured" and not timed:
            fields = ", ".join(TIMED_RUN_FIELDS)
            problems.append(ResultProblem(SELF_REPORTED, f"metrics.{metric.key}.source", "is 'measured' but "
                                          f"parameters carry no `beat2g1 timed-run` record ({fields}); measure it "
                                          "(`beat2g1 timed-run`, then `score --efficiency`) or mark it "
                                          "'self-reported'"))
    return problems


def recheck_release(record: Mapping[str, Any], release: Release, scored: Sequence[str] | None) -> list[ResultProblem]:
    """The result's encoder against the release's official one, its dataset fields against the release's."""
    problems = []
    if release.official_encoder is None and release.manifest_sha256 is not None:
        problems.append(ResultProblem(ENCODER, "encoder.sha256", f"the release {release.root} names no official FGD "
                                      f"encoder ({MANIFEST_NAME} field {OFFICIAL_ENCODER_KEY!r}), so this encoder "
                                      "cannot be confirmed; check against the published release, or pass --encoder"))
    elif release.official_encoder is not None and record["encoder"]["sha256"] != release.official_encoder:
        problems.append(ResultProblem(ENCODER, "encoder.sha256", f"is {record['encoder']['sha256'][:12]}, not the "
                                      f"official encoder {release.official_encoder[:12]} of {release.official_source}; "
                                      "score again with --encoder <the release's fgd_encoder.safetensors>"))
    if release.splits is None:
        return problems
    dataset = record["dataset"]
    if dataset["manifest_sha256"] != release.manifest_sha256:
        problems.append(ResultProblem(DATASET, "dataset.manifest_sha256", f"is {dataset['manifest_sha256'][:12]}, "
                                      f"the release {release.root} has {release.manifest_sha256[:12]}; score against "
                                      "the release itself (a build of your own differs at least in its manifest)"))
    split = dataset["split"]
    if split not in release.splits:
        problems.append(ResultProblem(DATASET, "dataset.split", f"{split!r} is not a split of the release (it has "
                                      f"{', '.join(release.splits)})"))
        return problems
    ids = release.splits[split]
    if dataset["clip_ids_sha256"] != clip_ids_sha256(ids):
        problems.append(ResultProblem(DATASET, "dataset.clip_ids_sha256", f"does not name the release's {split} "
                                      f"clip list ({clip_ids_sha256(ids)[:12]})"))
    if dataset["clips_in_split"] != len(ids):
        problems.append(ResultProblem(DATASET, "dataset.clips_in_split", f"is {dataset['clips_in_split']}, the "
                                      f"release's {split} split has {len(ids)} clips"))
    unknown = sorted(set(scored or ()) - set(ids))
    if unknown:
        problems.append(ResultProblem(DATASET, "per_clip.file", f"scores {len(unknown)} clip(s) not in the release's "
                                      f"{split} split, e.g. {unknown[0]!r}"))
    return problems


def recheck_result(record: Mapping[str, Any], per_clip: Path | None, release: Release) -> list[ResultProblem]:
    """Every problem of one result ``record`` (a schema-valid result JSON) with its per-clip file (None: missing, the
    leaderboard reports it) against ``release`` (module docstring)."""
    table = pq.read_table(per_clip) if per_clip is not None else None
    problems = recheck_aggregates(record, table) if table is not None else []
    scored = table.column("clip_id").to_pylist() if table is not None and "clip_id" in table.column_names else None
    return problems + recheck_self_reported(record) + recheck_release(record, release, scored)


__all__ = ["AGGREGATE", "DATASET", "ENCODER", "RELATIVE_TOLERANCE", "SELF_REPORTED", "Release",
           "ResultProblem", "open_release", "recheck_aggregates", "recheck_release", "recheck_result",
           "recheck_self_reported"]
