"""``beat2g1 retarget --motions``: SMPL-X parameter files in, G1 clips out, on the real PHUMA kick."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.cli import main
from beat2g1.motion import RobotMotion
from beat2g1.robot import fk
from beat2g1.smplx import Y_UP_TO_Z_UP, load_body_model, rest_joints, write_standin_body_model

PHUMA = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"


@pytest.fixture(scope="module")
def body_path(tmp_path_factory):
    return write_standin_body_model(tmp_path_factory.mktemp("body") / "standin.npz")


def write_z_up_copy(path: Path, body_path: Path) -> None:
    """The PHUMA kick as an AMASS SMPL-H file: Z-up (the exact inverse of the loader's conversion), 16 zero betas."""
    raw = np.load(PHUMA).astype(np.float64)
    pelvis = rest_joints(load_body_model(body_path), np.zeros(16))[0]
    orient = (Rotation.from_matrix(Y_UP_TO_Z_UP) * Rotation.from_rotvec(raw[:, 3:6])).as_rotvec()  # R R_go
    trans = (raw[:, :3] + pelvis) @ Y_UP_TO_Z_UP.T - pelvis  # R (trans + J0) - J0
    poses = np.zeros((len(raw), 156))
    poses[:, :3], poses[:, 3:66] = orient, raw[:, 6:69]
    np.savez(path, poses=poses, trans=trans, betas=np.zeros(16), mocap_framerate=np.array(30.0),
             gender=np.array("neutral"))


def qpos(out: Path, clip_id: str) -> RobotMotion:
    with np.load(out / "clips" / f"{clip_id}.npz") as data:
        return RobotMotion.from_qpos(data["qpos"], float(data["fps"]))


def test_retarget_parameter_files_quarantines_the_bad_ones(tmp_path, body_path, robot, capsys):
    folder = tmp_path / "motions"
    (folder / "amass" / "subject1").mkdir(parents=True)
    shutil.copy(PHUMA, folder)
    write_z_up_copy(folder / "amass" / "subject1" / "kick_zup.npz", body_path)
    np.savez(folder / "amass" / "needs_flag.npz", transl=np.zeros((40, 3)), global_orient=np.zeros((40, 3)),
             body_pose=np.zeros((40, 63)))
    (folder / "broken.npz").write_bytes(b"PK\x03\x04 truncated")
    (folder / "rerun").mkdir()
    np.save(folder / "rerun" / "phuma_kick.npy", np.load(PHUMA))  # the stem of an earlier file (path order)
    out = tmp_path / "g1"
    assert main(["retarget", "--motions", str(folder), "--out", str(out), "--body-model", str(body_path),
                 "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "quarantined needs_flag" in printed and "quarantined broken" in printed
    report = json.loads((out / "retarget_report.json").read_text())
    rows = {(r["clip_id"], Path(r["file"]).parent.name): r for r in report["clips"]}
    assert report["motions"] == {"path": str(folder), "up_axis": None, "fps": None}
    assert rows[("phuma_kick", "motions")]["error"] is None and rows[("kick_zup", "subject1")]["error"] is None
    assert rows[("needs_flag", "amass")]["error"].startswith("ConventionError: ")
    assert "up axis: cannot be told" in rows[("needs_flag", "amass")]["error"]
    assert rows[("broken", "motions")]["error"].startswith("ParamsFileError: ")
    assert "already taken" in rows[("phuma_kick", "rerun")]["error"]

    clip = json.loads((out / "clips" / "phuma_kick.json").read_text())
    record = clip["clip"]
    assert record["audio"] == "none" and record["audio_seconds"] == pytest.approx(146 / 30)
    assert (record["speaker"], record["emotion"], record["words"], record["end_frame"]) == ("motions", "unknown", [],
                                                                                            146)
    assert record["source"]["format"] == "phuma-npy" and record["source"]["fps_from"] == "file format"
    assert clip["retarget_report"]["frames"] == 146 and clip["body_model_is_standin"]
    zup = json.loads((out / "clips" / "kick_zup.json").read_text())["clip"]
    assert (zup["speaker"], zup["source"]["up_axis"], zup["source"]["joint_layout"]) == ("amass_subject1", "z",
                                                                                         "smplh-52")

    # Real motion: grounded, the stance foot stays planted while the other kicks high.
    motion = qpos(out, "phuma_kick")
    soles = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot).sole_points  # (T, 2, 14, 3)
    centre = soles.mean(axis=2)
    kick = int(np.argmax(centre[:, :, 2].max(axis=0)))
    stance = 1 - kick
    lifted = centre[:, kick, 2] > 0.3
    assert centre[:, kick, 2].max() > 0.6 and lifted.sum() > 10
    planted = soles[lifted, stance, :, 2].min(axis=1)
    assert np.all(np.abs(planted) < 0.02)
    speed = np.linalg.norm(np.diff(centre[:, stance, :2], axis=0), axis=1) * motion.fps
    assert speed[lifted[1:] & lifted[:-1]].max() < 0.15  # m/s: no sliding under the kick
    assert np.all((motion.root_pos[:, 2] > 0.6) & (motion.root_pos[:, 2] < 0.9))

    # The Z-up AMASS copy of the same motion, converted exactly, retargets to the same G1 motion.
    same = qpos(out, "kick_zup")
    np.testing.assert_allclose(same.root_pos, motion.root_pos, atol=5e-3)
    np.testing.assert_allclose(same.q, motion.q, atol=2e-2)

    # `beat2g1 filter` reads the clips (audio_seconds is the motion's length).
    assert main(["filter", "--g1", str(out), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    decision = json.loads((out / "clips" / "phuma_kick.decision.json").read_text())
    assert decision["clip_id"] == "phuma_kick"


def test_flags_describe_parameter_files_only(tmp_path, body_path, capsys):
    smplx = tmp_path / "s.npz"
    raw = np.load(PHUMA)[:60].astype(np.float64)
    np.savez(smplx, transl=raw[:, :3], global_orient=raw[:, 3:6], body_pose=raw[:, 6:69])
    out = tmp_path / "g1"
    assert main(["retarget", "--motions", str(smplx), "--up-axis", "y", "--fps", "60", "--out", str(out),
                 "--body-model", str(body_path), "--quiet"]) == 0
    source = json.loads((out / "clips" / "s.json").read_text())["clip"]["source"]
    assert (source["up_axis_from"], source["fps_from"], source["source_frames"], source["frames"]) == ("flag", "flag",
                                                                                                       60, 30)
    assert main(["retarget", "--clips", str(tmp_path), "--up-axis", "z", "--out", str(out), "--body-model",
                 str(body_path)]) == 2
    assert "--up-axis: describe SMPL-X parameter files: use them with --motions" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["retarget", "--clips", str(tmp_path), "--motions", str(smplx), "--out", str(out), "--body-model",
              str(body_path)])
    assert "not allowed with argument" in capsys.readouterr().err
