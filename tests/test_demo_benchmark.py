"""The demo's benchmark step: encoder, reference rows, scores, leaderboard site (at test size)."""

from __future__ import annotations

import json

from beat2g1.hashing import file_sha256
from benchmark.scoring import BENCHMARK_VERSION, METRIC_SET
from leaderboard.schema import validate as check_result_schema


def _by_id(records):
    return {record["entry"]["id"]: record for record in records}


def test_reference_rows_rank_sensibly(demo_benchmark):
    _, result = demo_benchmark
    rows = _by_id(result.records)
    assert {"ground-truth", "mean-pose", "random-clip", "audio-energy-arms"} <= set(rows)

    def value(entry, key):
        return rows[entry]["metrics"][key]["value"]

    others = [e for e in rows if e != "ground-truth"]
    assert all(value("ground-truth", "fgd") < value(e, "fgd") for e in others)
    assert all(value("mean-pose", "delta_div") >= value(e, "delta_div") for e in others)
    assert all(value("mean-pose", "mm") <= value(e, "mm") for e in others if value(e, "mm") is not None)
    assert value("random-clip", "mm") > value("mean-pose", "mm") == 0.0


def test_results_carry_the_encoder_and_pass_the_leaderboard_schema(demo_benchmark):
    out, result = demo_benchmark
    assert result.encoder_sha256 == file_sha256(out / "dataset" / "fgd_encoder.safetensors")
    for path in sorted((out / "results").glob("*.json")):
        record = json.loads(path.read_text())
        assert check_result_schema(record) == [], path
        assert record["encoder"]["sha256"] == result.encoder_sha256
        assert record["metrics"]["fgd"]["parameters"]["encoder_sha256"] == result.encoder_sha256


def test_site_lists_every_row_with_its_preview_video(demo_benchmark):
    out, result = demo_benchmark
    index = result.site_index.read_text()
    for record in result.records:
        entry = out / "site" / "entries" / f"{record['entry']['id']}.html"
        assert entry.is_file() and record["entry"]["method"].split(" (")[0] in index
        (preview,) = record["previews"]
        assert preview["file"].endswith(".mp4") and preview["poster"].endswith(".jpg")
        assert preview["frames"] == 3 and preview["fps"] == 10.0  # the first 0.3 s at 10 fps
        assert '<video controls preload="metadata"' in entry.read_text()


def test_two_val_clips_are_rendered_beside_the_reference_with_speech(demo_benchmark):
    from tests.render.media import streams

    out, result = demo_benchmark
    report = json.loads((out / "renders" / "render_report.json").read_text())
    assert len(result.renders) == len(report["videos"]) == 2 and report["source"]["kind"] == "submission"
    for video in report["videos"]:
        lines, duration = streams(out / "renders" / video["path"])
        assert any("Audio: aac" in s for s in lines) and any("128x72" in s for s in lines)
        assert video["frames"] == 3 and abs(duration - 0.3) <= 0.1


def test_score_command_writes_a_result_and_refuses_an_invalid_submission(demo_benchmark, tmp_path, capsys):
    import numpy as np

    from beat2g1.cli import main

    out, _ = demo_benchmark
    dataset = out / "dataset"
    result = tmp_path / "mean-pose.json"
    assert main(["score", str(out / "submissions" / "mean-pose"), "--dataset", str(dataset), "--out", str(result),
                 "--previews", "0", "--kind", "baseline"]) == 0
    assert "Mean pose" in capsys.readouterr().out
    assert json.loads(result.read_text())["metrics"] == json.loads(
        (out / "results" / "mean-pose.json").read_text())["metrics"]  # the same numbers as the demo's
    broken = tmp_path / "broken"
    import shutil

    shutil.copytree(out / "submissions" / "mean-pose", broken)
    first = sorted((broken / "motions").iterdir())[0]
    np.save(first / "3.npy", np.zeros((5, 12)))
    assert main(["score", str(broken), "--dataset", str(dataset), "--out", str(tmp_path / "b.json")]) == 1
    assert "E_SHAPE" in capsys.readouterr().out and not (tmp_path / "b.json").exists()
    assert main(["score", str(broken), "--dataset", str(dataset), "--out", str(tmp_path / "c.json"),
                 "--encoder", str(tmp_path / "missing.safetensors")]) == 2
    assert "fgd-train" in capsys.readouterr().err


def test_the_smoothed_sgdit_row_is_named_and_smoother(demo_benchmark):
    _, result = demo_benchmark
    rows = _by_id(result.records)
    sampled, smoothed = rows["sgdit-demo"], rows["sgdit-demo-smoothed"]
    assert "smooth" not in sampled["entry"]["method"]
    assert smoothed["entry"]["method"].endswith(", smoothed (sigma 1 frames)")
    assert smoothed["statistics"]["prediction"]["jerk"] < sampled["statistics"]["prediction"]["jerk"]


def test_physical_feasibility_columns_beside_the_papers(demo_benchmark):
    """Every demo row has the two physical metrics (benchmark v2) with the reference's share beside them, and
    the ground truth scores its own reference share; the paper's columns come first, unchanged."""
    _, result = demo_benchmark
    rows = _by_id(result.records)
    for record in rows.values():
        assert record["benchmark_version"] == BENCHMARK_VERSION and list(record["metrics"]) == list(METRIC_SET.keys())
        for key in ("zmp_outside", "over_limit"):
            assert 0.0 <= record["metrics"][key]["value"] <= 1.0
            assert record["statistics"]["reference"][key] == rows["ground-truth"]["metrics"][key]["value"]
    index = result.site_index.read_text()
    assert "Physical feasibility" in index and 'data-key="zmp_outside"' in index
