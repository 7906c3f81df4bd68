"""perf/rehearsal.py at a tiny size: every step of the main job runs as its command, exits 0 and is measured, the
sample's broken files are counted as quarantined, and the projection states its assumptions; its account of bad
input flags a broken take quarantined with the wrong error, a take lost and a clean take quarantined."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_rehearsal_runs_every_step_and_measures_it(tmp_path):
    out = tmp_path / "rehearsal"
    subprocess.run([sys.executable, str(ROOT / "perf" / "rehearsal.py"), "--hours", "0.01", "--workers", "1",
                    "--out", str(out), "--sgdit-minutes", "0.2", "--fgd-epochs", "1", "--samples", "2",
                    "--render-clips", "1"], check=True, capture_output=True, text=True, timeout=600)
    record = json.loads((out / "rehearsal.json").read_text())
    assert list(record["steps"]) == ["sample", "build", "verify", "ablate", "fgd-train", "baselines", "sgdit-train",
                                     "sgdit-predict", "score", "leaderboard", "export", "render"]
    for name, step in record["steps"].items():
        assert step["wall_s"] > 0 and step["cpu_s"] > 0 and step["driver_peak_rss_mb"] > 50, name
        assert step["per_hour"]["wall_s"] == pytest.approx(step["wall_s"] / record["hours_of_motion"])
    assert record["steps"]["build"]["processes"] is None and record["steps"]["build"]["workers_seen"] >= 1
    assert {name: step["scales"] for name, step in record["steps"].items() if step["scales"] != "hours"} == {
        "fgd-train": "fixed", "baselines": "val", "sgdit-train": "fixed", "sgdit-predict": "val", "score": "val",
        "leaderboard": "fixed", "export": "val", "render": "fixed"}
    assert 0 < record["val_hours"] < record["kept_hours"] <= record["hours_of_motion"]
    assert 0.03 < record["hours_of_motion"] < 0.1     # six sound takes of 30-60 s
    assert set(record["quarantined"]) == {"1_ada_0_3_3", "3_cleo_0_3_3", "5_eun_0_3_3"}
    assert all(f"{q['take']}." in q["reason"] and "Fix:" in q["reason"] for q in record["quarantined"].values())
    assert {what: (kind["expected"], kind["quarantined"]) for what, kind in record["defects"].items()} == {
        "truncated npz": (1, 1), "an MP3 stream named .wav": (1, 1), "malformed TextGrid": (1, 1)}
    assert record["lost"] == [] and record["unexpected"] == []
    for cores in (8, 64):
        projected = record["projection"][f"{cores}_cores"]
        job = ("build", "verify", "ablate", "fgd-train", "baselines", "sgdit-train", "sgdit-predict", "score",
               "leaderboard")
        assert projected["total_s"] == pytest.approx(sum(projected["steps_s"][name] for name in job))
    assert record["projection"]["8_cores"]["steps_s"]["build"] > record["projection"]["64_cores"]["steps_s"]["build"]
    assert len(record["projection"]["assumptions"]) >= 3
    results = json.loads((out / "results" / "sgdit.json").read_text())
    assert "mm" in json.dumps(results)


def test_the_account_of_bad_input_flags_a_wrong_error_a_lost_take_and_a_clean_take_quarantined(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "perf"))
    import rehearsal

    def broken(file, what, expected_error):
        return {"file": file, "what": what, "expected_error": expected_error}

    meta = {"takes": [{"id": "1_ada_0_1_1"}, {"id": "1_ada_0_2_2"}, {"id": "2_bram_0_1_1"},
                      {"id": "2_bram_0_3_3", "broken": broken("textgrid", "no TextGrid", "MissingPartnerError")},
                      {"id": "5_eun_0_61_61", "broken": broken("motion", "NaN poses", "MotionFileError")},
                      {"id": "3_cleo_0_3_3", "broken": broken("audio", "MP3", "AudioFileError")}]}
    quarantined = [("discover", "corpus/beat_english_v2.0.0/smplxflame_30/2_bram_0_3_3.npz", "MissingPartnerError"),
                   ("segment", "5_eun_0_61_61", "NonFiniteFramesError"),   # a MotionFileError: as expected
                   ("segment", "3_cleo_0_3_3", "TextGridError")]
    report = {"quarantined": [{"stage": stage, "item": item, "error_type": error, "message": f"{item}: why"}
                              for stage, item, error in quarantined]}
    record = rehearsal.account(meta, report, built={"1_ada_0_1_1", "1_ada_0_2_2", "2_bram_0_1_1"})
    assert {what: (k["expected"], k["quarantined"]) for what, k in record["defects"].items()} == {
        "no TextGrid": (1, 1), "NaN poses": (1, 1), "MP3": (1, 0)}
    assert record["quarantined"]["corpus/beat_english_v2.0.0/smplxflame_30/2_bram_0_3_3.npz"]["take"] == "2_bram_0_3_3"
    assert rehearsal.failures(record) == ["3_cleo_0_3_3 (MP3): expected AudioFileError, got TextGridError at segment"]
    report["quarantined"].append({"stage": "retarget", "item": "1_ada_0_2_2-000012", "error_type": "NoSolutionFound",
                                  "message": "1_ada_0_2_2-000012: no IK solution"})
    record = rehearsal.account(meta, report, built={"1_ada_0_1_1", "1_ada_0_2_2"})
    assert record["lost"] == ["2_bram_0_1_1"] and record["unexpected"] == ["1_ada_0_2_2-000012"]
    assert len(rehearsal.failures(record)) == 3
