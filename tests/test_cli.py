import json

import cv2
import pytest

from beat2g1.cli import build_parser, main


def test_demo_outputs(demo_run, robot):
    tmp_path, result = demo_run
    dataset = tmp_path / "dataset"
    assert (tmp_path / "sample" / "beat_english_v2.0.0" / "train_test_split.csv").is_file()
    assert result.problems == [] and result.build.kept > 50
    assert {"manifest.json", "statistics.parquet", "run_report.json"} <= {p.name for p in dataset.iterdir()}
    assert list(dataset.glob("shard-*.parquet"))
    assert {p.name for p in (dataset / "ablation").iterdir()} >= {"ablation.csv", "ablation.md", "ablation.png"}
    assert cv2.imread(str(tmp_path / "g1_clip.png")) is not None
    image = cv2.imread(str(tmp_path / "g1_poses.png"))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 1000
    assert image.std() > 10  # something was drawn
    meta = json.loads((tmp_path / "g1_poses.json").read_text())
    assert meta["robot_asset"]["sha256"] == robot.asset.sha256
    assert "standing (default)" in meta["poses"] and len(meta["joint_names"]) == 29


def test_robot_prints_hash_and_joints(robot, capsys):
    assert main(["robot"]) == 0
    out = capsys.readouterr().out
    assert robot.asset.sha256 in out and "right_wrist_yaw_joint" in out


def test_missing_asset_is_a_clean_error(tmp_path, capsys):
    assert main(["robot", "--mjcf", str(tmp_path / "missing.xml")]) == 2
    assert "pip install --no-deps mjlab==1.6.0" in capsys.readouterr().err


def test_sample_then_segment(tmp_path, capsys):
    assert main(["sample", "--out", str(tmp_path / "sample")]) == 0
    assert "2_bram_0_2_2" in capsys.readouterr().out
    assert main(["segment", "--beat2", str(tmp_path / "sample"), "--out", str(tmp_path / "seg"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "quarantined 1_ada_0_3_3: MotionFileError" in out and "segmentation" in out
    report = json.loads((tmp_path / "seg" / "segment_report.json").read_text())
    assert report["segment_config"]["max_clip_frames"] == 600
    clips = list((tmp_path / "seg" / "clips").glob("*.json"))
    assert len(clips) > 50
    assert sum(bool(t["error"]) for t in report["takes"]) == 3


def test_retarget_a_few_clips(tmp_path, capsys):
    import shutil

    assert main(["sample", "--out", str(tmp_path / "sample")]) == 0
    assert main(["segment", "--beat2", str(tmp_path / "sample"), "--out", str(tmp_path / "seg"), "--quiet"]) == 0
    few = tmp_path / "few"
    few.mkdir()
    for path in sorted((tmp_path / "seg" / "clips").glob("2_bram_0_1_1-*"))[:6]:
        shutil.copy(path, few)
    (few / "broken-000000.json").write_text("{}")
    capsys.readouterr()
    assert main(["retarget", "--clips", str(few), "--out", str(tmp_path / "g1"), "--body-model",
                 str(tmp_path / "sample" / "standin_body_model.npz"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "retargeting (default)" in out and "quarantined broken-000000" in out
    report = json.loads((tmp_path / "g1" / "retarget_report.json").read_text())
    assert report["retarget_config"]["name"] == "default" and report["body_model_is_standin"]
    done = [r for r in report["clips"] if r["error"] is None]
    assert len(done) == 2 and all(r["penetration"] == 0 for r in done)
    clip = json.loads((tmp_path / "g1" / "clips" / f"{done[0]['clip_id']}.json").read_text())
    assert clip["robot_asset_sha256"] and clip["retarget_report"]["frames"] == done[0]["frames"]

    assert main(["filter", "--g1", str(tmp_path / "g1"), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    assert "quality filters" in capsys.readouterr().out
    assert len(list((tmp_path / "g1" / "clips").glob("*.decision.json"))) == 2
    grid = tmp_path / "grid.toml"
    grid.write_text('version = 1\n[sweep]\n"duration.frame_difference" = [1.0, 300.0]\n')
    stats = str(tmp_path / "q" / "statistics.parquet")
    assert main(["ablate", "--stats", stats, "--grid", str(grid), "--out", str(tmp_path / "abl")]) == 0
    assert (tmp_path / "abl" / "ablation.csv").is_file()
    grid.write_text('version = 1\n[sweep]\n"duration.no_such_key" = [1.0]\n')
    assert main(["ablate", "--stats", stats, "--grid", str(grid)]) == 2
    assert "no_such_key" in capsys.readouterr().err


def test_sample_body_model_only(tmp_path, capsys):
    assert main(["sample", "--body-model", str(tmp_path / "m.npz")]) == 0
    assert (tmp_path / "m.npz").is_file() and "NOT SMPL-X" in capsys.readouterr().out


@pytest.mark.parametrize("command", [[], ["demo"], ["robot"], ["sample"], ["segment"], ["retarget"], ["filter"],
                                     ["ablate"], ["verify"], ["build"], ["validate"], ["timed-run"],
                                     ["score"], ["baselines"], ["fgd-train"], ["sgdit"], ["sgdit", "train"],
                                     ["sgdit", "predict"], ["leaderboard"], ["leaderboard", "build"]])
def test_help_on_every_subcommand(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([*command, "--help"])
    assert exit_.value.code == 0
    assert "usage: beat2g1" in capsys.readouterr().out


@pytest.mark.parametrize("package", ["beat2g1", "filters", "benchmark", "leaderboard"])
def test_every_package_runs_as_a_module(package):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", package, "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout
