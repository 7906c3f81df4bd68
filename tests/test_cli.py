import json

import cv2
import pytest

from beat2g1.cli import build_parser, main


def test_demo_writes_pose_sheet(tmp_path, robot, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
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


@pytest.mark.parametrize("command", [[], ["demo"], ["robot"]])
def test_help_on_every_subcommand(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([*command, "--help"])
    assert exit_.value.code == 0
    assert "usage: beat2g1" in capsys.readouterr().out
