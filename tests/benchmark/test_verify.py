"""``beat2g1 score --verify``: every demo row re-scored from its submission is identical to its result file (in one
run, on one prepared reference); an edited result names the fields that differ; another encoder file is said."""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest

from beat2g1.cli import main
from benchmark.fgd import load_encoder
from benchmark.scoring import ScoreConfig, prepare_reference
from benchmark.scoring.verify import verify_result


@pytest.fixture(scope="module")
def demo_reference(demo_benchmark):
    out, _ = demo_benchmark
    return prepare_reference(out / "dataset", ScoreConfig()), load_encoder(out / "dataset" / "fgd_encoder.safetensors")


def test_every_demo_row_verifies_identical(demo_benchmark, demo_reference):
    out, result = demo_benchmark
    reference, encoder = demo_reference
    for record in result.records:
        entry = record["entry"]["id"]
        verification = verify_result(out / "results" / f"{entry}.json", out / "submissions" / entry, reference,
                                     encoder)
        assert verification.identical, (entry, [str(d) for d in verification.differences])
        assert verification.same_encoder and "code" in verification.not_compared
        measured = record["metrics"]["ms_per_frame"]["source"] == "measured" and \
            record["metrics"]["ms_per_frame"]["value"] is not None
        assert ("metrics.ms_per_frame" in verification.not_compared) == measured, entry  # SGDiT's timed runs


def test_reference_rows_scored_on_two_processes_verify_identical(demo_benchmark, demo_reference, tmp_path):
    from benchmark.baselines.simple import REFERENCE_ROWS
    from benchmark.scoring.run import write_and_score_reference_rows

    out, _ = demo_benchmark
    reference, encoder = demo_reference
    records = write_and_score_reference_rows(out / "dataset", tmp_path / "submissions", tmp_path / "results", "val",
                                             encoder, previews=0, workers=2)
    assert [r["entry"]["id"] for r in records] == list(REFERENCE_ROWS)
    for entry in REFERENCE_ROWS:
        verification = verify_result(tmp_path / "results" / f"{entry}.json", tmp_path / "submissions" / entry,
                                     reference, encoder)
        assert verification.identical, (entry, [str(d) for d in verification.differences])


def test_an_edited_result_lists_the_fields_that_differ_and_another_encoder_is_said(demo_benchmark, demo_reference,
                                                                                   tmp_path, capsys):
    out, _ = demo_benchmark
    reference, encoder = demo_reference
    for suffix in (".json", ".clips.parquet"):
        shutil.copyfile(out / "results" / f"mean-pose{suffix}", tmp_path / f"mean-pose{suffix}")
    record = json.loads((tmp_path / "mean-pose.json").read_text())
    record["metrics"]["delta_div"]["value"] += 0.5
    record["coverage"]["frames_scored"] -= 1
    record["metrics"]["fgd"]["value"] += 1.0  # not compared: scored below with another encoder file
    (tmp_path / "mean-pose.json").write_text(json.dumps(record))
    other = dataclasses.replace(encoder, sha256="0" * 64)  # the same weights under another file's hash
    verification = verify_result(tmp_path / "mean-pose.json", out / "submissions" / "mean-pose", reference, other)
    assert {d.field for d in verification.differences} == {"metrics.delta_div.value", "coverage.frames_scored"}
    assert not verification.same_encoder and {"encoder", "metrics.fgd"} <= set(verification.not_compared)
    assert "is not the result's own file" in verification.encoder_line()
    # `beat2g1 score --verify` itself runs in tests/leaderboard/test_submission_path.py; one of --out, --verify:
    assert main(["score", str(out / "submissions" / "mean-pose"), "--dataset", str(out / "dataset")]) == 2
    assert "--out RESULT.json" in capsys.readouterr().err
