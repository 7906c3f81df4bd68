"""perf/rehearsal.py at a tiny size: every step of the main job runs as its command, exits 0 and is measured, the
sample's broken files are counted as quarantined, and the projection states its assumptions."""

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
    for cores in (8, 64):
        projected = record["projection"][f"{cores}_cores"]
        job = ("build", "verify", "ablate", "fgd-train", "baselines", "sgdit-train", "sgdit-predict", "score",
               "leaderboard")
        assert projected["total_s"] == pytest.approx(sum(projected["steps_s"][name] for name in job))
    assert record["projection"]["8_cores"]["steps_s"]["build"] > record["projection"]["64_cores"]["steps_s"]["build"]
    assert len(record["projection"]["assumptions"]) >= 3
    results = json.loads((out / "results" / "sgdit.json").read_text())
    assert "mm" in json.dumps(results)
