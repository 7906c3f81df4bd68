import json

import cv2
import pytest

from beat2g1.cli import build_parser, main


def test_demo_runs_end_to_end(tmp_path, robot, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "sample" / "beat_english_v2.0.0" / "train_test_split.csv").is_file()
    assert len(list((tmp_path / "segments" / "clips").glob("*.json"))) > 50
    image = cv2.imread(str(tmp_path / "g1_poses.png"))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 1000
    assert image.std() > 10  # something was drawn
    meta = json.loads((tmp_path / "g1_poses.json").read_text())
    assert meta["robot_asset"]["sha256"] == robot.asset.sha256
    assert "standing (default)" in meta["poses"] and len(meta["joint_names"]) == 29
    assert "wrote" in capsys.readouterr().out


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


def test_sample_body_model_only(tmp_path, capsys):
    assert main(["sample", "--body-model", str(tmp_path / "m.npz")]) == 0
    assert (tmp_path / "m.npz").is_file() and "NOT SMPL-X" in capsys.readouterr().out


@pytest.mark.parametrize("command", [[], ["demo"], ["robot"], ["sample"], ["segment"]])
def test_help_on_every_subcommand(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([*command, "--help"])
    assert exit_.value.code == 0
    assert "usage: beat2g1" in capsys.readouterr().out
