"""``beat2g1 score --verify RESULT.json SUBMISSION``: score the submission again and compare with its result file.

Every field of the result JSON is compared, exactly, with the one the new score writes, and the per-clip table with
the result's per-clip Parquet, except what never follows from the submission and the dataset:

* ``code`` (toolkit version, commit, Python, NumPy, torch, platform: the machine that scored it), ``previews`` and
  ``per_clip`` (file names and the Parquet's sha256; its contents are compared table to table);
* FGD and the encoder record, when the FGD encoder used here is not the file the result was scored with (an encoder
  trained on another machine is another file, see README "FGD encoder"): score with the result's own file
  (``--encoder``) to compare them.  With the same file, the machine does not matter and FGD is compared;
* efficiency figures measured by ``beat2g1 timed-run`` (they are not re-run), unless a ``--efficiency`` record is
  given.

A :class:`Verification` lists every :class:`Difference` (dotted field, recorded and re-scored value) and every
field left out with its reason; it is :attr:`~Verification.identical` when nothing compared differs.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from benchmark.scoring.metric_set import EFFICIENCY_GROUP, METRIC_SET
from benchmark.scoring.result import PER_CLIP_SUFFIX, read_result
from benchmark.scoring.score import ReferenceData, ScoreConfig, ScoreError, score_submission

#: Top-level fields of a result that never follow from the submission and the dataset (module docstring).
NOT_SCORED = {"code": "the machine and code versions that scored it", "previews": "rendered videos",
              "per_clip": "file name and sha256 (its table is compared)"}


@dataclass(frozen=True)
class Difference:
    """A field whose recorded value differs from the re-scored one (``per_clip.<column>``: a per-clip column)."""

    field: str
    recorded: Any
    rescored: Any

    def __str__(self) -> str:
        return f"{self.field}: recorded {self.recorded!r}, re-scored {self.rescored!r}"


@dataclass(frozen=True)
class Verification:
    """What :func:`verify_result` found: differences, fields left out (``field -> why``) and the encoder used."""

    result: Path
    differences: tuple[Difference, ...]
    not_compared: Mapping[str, str]
    encoder_path: Path | None
    encoder_sha256: str
    same_encoder: bool

    @property
    def identical(self) -> bool:
        """True when every compared field equals the result's."""
        return not self.differences

    def encoder_line(self) -> str:
        """Which FGD encoder file re-scored it, and whether it is the result's own."""
        where = f"{self.encoder_path} " if self.encoder_path else ""
        if self.same_encoder:
            return (f"FGD encoder {where}(sha256 {self.encoder_sha256[:12]}): the result's own file, so FGD is "
                    "compared (the machine that trained or scored it does not matter)")
        return (f"FGD encoder {where}(sha256 {self.encoder_sha256[:12]}) is not the result's own file: FGD and the "
                "encoder record are not compared; pass the result's file with --encoder to compare them")


def _differences(recorded: Any, rescored: Any, path: str) -> Iterator[Difference]:
    """Every leaf where two JSON values differ (objects key by key, lists item by item, numbers exactly)."""
    if isinstance(recorded, dict) and isinstance(rescored, dict):
        for key in dict.fromkeys([*recorded, *rescored]):
            child = f"{path}.{key}" if path else str(key)
            if key not in recorded or key not in rescored:
                yield Difference(child, recorded.get(key, "<absent>"), rescored.get(key, "<absent>"))
            else:
                yield from _differences(recorded[key], rescored[key], child)
    elif isinstance(recorded, list) and isinstance(rescored, list) and len(recorded) == len(rescored):
        for k, (a, b) in enumerate(zip(recorded, rescored, strict=True)):
            yield from _differences(a, b, f"{path}.{k}")
    elif recorded != rescored:
        yield Difference(path, recorded, rescored)


def _same_column(stored: pa.ChunkedArray, new: pa.ChunkedArray) -> bool:
    """Equal per-clip columns (floats bit for bit, NaN where the other has NaN: a metric a clip has no value of)."""
    if pa.types.is_floating(stored.type) and pa.types.is_floating(new.type):
        return np.array_equal(stored.to_numpy(), new.to_numpy(), equal_nan=True)
    return stored.equals(new)


def _left_out(record: Mapping[str, Any], same_encoder: bool, efficiency: bool) -> dict[str, str]:
    left = dict(NOT_SCORED)
    if not same_encoder:
        left["encoder"] = left["metrics.fgd"] = "scored with another FGD encoder file"
    if not efficiency:
        for metric in METRIC_SET:
            recorded = record["metrics"].get(metric.key)
            if metric.group == EFFICIENCY_GROUP and recorded is not None and recorded["source"] == "measured" \
                    and recorded["value"] is not None:
                left[f"metrics.{metric.key}"] = "measured by `beat2g1 timed-run`, not re-run (pass --efficiency)"
    return left


def verify_result(result_json: str | os.PathLike[str], submission: str | os.PathLike[str],
                  reference: ReferenceData, encoder: Any, *, efficiency: Mapping[str, Any] | None = None,
                  retargeter: Any = None, robot: Any = None) -> Verification:
    """Score ``submission`` again against ``reference`` (prepared for the result's split) with ``encoder`` and
    compare with the result file ``result_json`` (module docstring).

    Raises:
        ScoreError: the result file is unreadable, or the submission does not validate.
    """
    path = Path(result_json)
    try:
        record = read_result(path)
    except (OSError, ValueError) as error:
        raise ScoreError(f"{path}: cannot read the result file ({error}); pass the NAME.json `beat2g1 score` "
                         "wrote") from error
    entry = record["entry"]
    config = ScoreConfig(split=record["dataset"]["split"])
    rescored = score_submission(submission, reference, encoder, config, entry_id=entry["id"], kind=entry["kind"],
                                efficiency=efficiency, retargeter=retargeter, robot=robot)
    same_encoder = encoder.sha256 == record["encoder"]["sha256"]
    left = _left_out(record, same_encoder, efficiency is not None)
    written = json.loads(json.dumps(rescored.record, allow_nan=False))  # as the result file holds it
    differences = [d for d in _differences(record, written, "")
                   if not any(d.field == f or d.field.startswith(f + ".") for f in left)]
    per_clip = path.parent / record["per_clip"]["file"] if "per_clip" in record else None
    if per_clip is None or not per_clip.is_file():
        differences.append(Difference("per_clip.file", str(per_clip), f"a {PER_CLIP_SUFFIX} file"))
    else:
        stored = pq.read_table(per_clip)
        new = rescored.per_clip
        for name in dict.fromkeys([*stored.column_names, *new.column_names]):
            if name not in stored.column_names or name not in new.column_names:
                differences.append(Difference(f"per_clip.{name}", name in stored.column_names,
                                              name in new.column_names))
            elif not _same_column(stored.column(name), new.column(name)):
                differences.append(Difference(f"per_clip.{name}", "stored column", "differs"))
    return Verification(path, tuple(differences), left, getattr(encoder, "path", None), encoder.sha256, same_encoder)


__all__ = ["NOT_SCORED", "Difference", "Verification", "verify_result"]
