"""Export formats: round trips against MuJoCo and against mjlab's own loaders, the driver's files and bad input."""

from __future__ import annotations

import ast
import importlib.util
import json
import pickle

import mujoco
import numpy as np
import pytest
import soundfile as sf

from beat2g1.export import (
    EXPORT_MANIFEST,
    FORMATS,
    MJLAB_KEYS,
    ExportClip,
    ExportConfig,
    ExportError,
    ExportMotion,
    export_clips,
    gmr_motion,
    mjlab_motion,
    read_csv,
    replay_mjlab,
    resample_qpos,
)
from beat2g1.export.tracking import qpos_from_mjlab
from beat2g1.hashing import file_sha256
from beat2g1.robot import ROBOT_NAME, load_g1
from beat2g1.robot.asset import mjlab_root

MJLAB = mjlab_root()  # the files of the mjlab wheel the G1 asset comes from


@pytest.fixture(scope="module")
def robot():
    return load_g1()


def _gesture(robot, frames: int = 75, seed: int = 0) -> np.ndarray:
    """A turning, swaying, gesturing clip: qpos (T, 36) at 30 fps."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / 30.0
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    qpos[:, :3] += np.hstack([0.2 * t, 0.05 * np.sin(2 * t), 0.02 * np.sin(5 * t)])
    yaw, roll = 0.8 * t[:, 0] - 2.5, 0.1 * np.sin(3 * t[:, 0])  # crosses the quaternion hemisphere
    qpos[:, 3:7] = np.stack([np.cos(yaw / 2) * np.cos(roll / 2), np.cos(yaw / 2) * np.sin(roll / 2),
                             np.sin(yaw / 2) * np.sin(roll / 2), np.sin(yaw / 2) * np.cos(roll / 2)], axis=1)
    qpos[:, 7:] += 0.3 * np.sin(2 * np.pi * (0.5 + rng.random(29)) * t + rng.random(29) * 6)
    qpos[:, 7:] = np.clip(qpos[:, 7:], robot.joint_lower, robot.joint_upper)
    return qpos


def _clip(robot, clip_id: str = "1_a_0_1_1-000000", frames: int = 75) -> ExportClip:
    audio = np.round(np.sin(np.arange(frames * 16000 // 30) * 0.05) * 12000) / 32768
    return ExportClip(clip_id, "1_a", "1_a_0_1_1", 30, 30 + frames, "hello robot", (("hello", 0.1, 0.5),
                      ("robot", 0.6, 1.2)), audio.astype(np.float32), 16000, 30.0,
                      (ExportMotion(clip_id, 0, _gesture(robot, frames)),))


def test_resampling_at_the_native_rate_is_exact_and_keeps_the_last_frame(robot):
    qpos = _gesture(robot, 76)  # 2.5 s: the last frame lies on the 50 fps grid
    assert np.array_equal(resample_qpos(qpos, 30, 30), qpos)
    up = resample_qpos(qpos, 30, 50)
    assert len(up) == 126 and np.array_equal(up[0], qpos[0]) and np.array_equal(up[-1], qpos[-1])
    assert np.array_equal(up[5], qpos[3])  # t = 0.1 s falls on input frame 3
    assert np.allclose(np.linalg.norm(up[:, 3:7], axis=1), 1.0)


def test_mjlab_motion_matches_mujoco_kinematics_and_velocities(robot):
    motion = mjlab_motion(_gesture(robot), 30, 50, robot)
    assert list(motion) == list(MJLAB_KEYS)
    assert motion["fps"].dtype == np.float64 and motion["fps"].shape == (1,) and motion["fps"][0] == 50
    assert all(motion[k].dtype == np.float32 for k in MJLAB_KEYS[1:])
    assert motion["body_pos_w"].shape == (124, robot.num_bodies, 3)
    model, data = robot.model, mujoco.MjData(robot.model)
    res = np.zeros(6)
    for t in (0, 37, 123):
        data.qpos[:] = qpos_from_mjlab(motion)[t]
        mujoco.mj_kinematics(model, data)
        assert np.abs(data.xpos[1:] - motion["body_pos_w"][t]).max() <= 1e-6
        quat = data.xquat[1:] * np.sign(data.xquat[1:, :1])
        assert np.abs(quat - motion["body_quat_w"][t]).max() <= 1e-6
        data.qvel[:3] = motion["body_lin_vel_w"][t, 0]
        data.qvel[3:6] = data.xmat[1].reshape(3, 3).T @ motion["body_ang_vel_w"][t, 0]  # free joint: body frame
        data.qvel[6:] = motion["joint_vel"][t]
        mujoco.mj_forward(model, data)
        for b in range(robot.num_bodies):
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, b + 1, res, 0)
            assert np.abs(res[:3] - motion["body_ang_vel_w"][t, b]).max() <= 1e-5
            assert np.abs(res[3:] - motion["body_lin_vel_w"][t, b]).max() <= 1e-5


def _mjlab_class(file: str, name: str) -> type:
    """Class ``name`` of an installed mjlab file, executed with only numpy, torch and mjlab's math module (mjlab's
    package imports warp and tyro, which are not installed)."""
    spec = importlib.util.spec_from_file_location("mjlab_math", MJLAB / "utils" / "lab_api" / "math.py")
    math_module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(math_module)
    tree = ast.parse((MJLAB / file).read_text())
    node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name)
    import torch

    namespace = {"np": np, "torch": torch, **vars(math_module)}
    exec(compile(ast.Module([node], []), str(MJLAB / file), "exec"), namespace)
    return namespace[name]


def test_csv_and_npz_agree_with_mjlab_converter_and_loader(robot, tmp_path, capsys):
    clip = _clip(robot)
    csv_out = export_clips([clip], tmp_path / "csv", ExportConfig("csv"), robot)
    npz_out = export_clips([clip], tmp_path / "npz", ExportConfig("mjlab"), robot)
    ours = dict(np.load(npz_out.out / f"{clip.clip_id}.npz", allow_pickle=False))
    converter = _mjlab_class("scripts/csv_to_npz.py", "MotionLoader")(
        str(csv_out.out / f"{clip.clip_id}.csv"), 30, 50, "cpu")
    n = converter.output_frames
    assert len(ours["joint_pos"]) - n in (0, 1)  # mjlab's arange drops the endpoint frame
    pairs = [("joint_pos", converter.motion_dof_poss), ("joint_vel", converter.motion_dof_vels)]
    for key, theirs in pairs:
        # interior velocities agree; mjlab's one-sided edge differences at its own (shorter) last frame differ
        assert np.abs(ours[key][:n - 1] - theirs.numpy()[:n - 1]).max() <= 2e-4, key
    assert np.abs(ours["body_pos_w"][:n, 0] - converter.motion_base_poss.numpy()).max() <= 1e-6
    assert np.abs(ours["body_quat_w"][:n, 0] - converter.motion_base_rots.numpy()
                  * np.sign(converter.motion_base_rots.numpy()[:, :1])).max() <= 1e-5
    assert np.abs(ours["body_lin_vel_w"][:n - 1, 0] - converter.motion_base_lin_vels.numpy()[:n - 1]).max() <= 2e-4
    assert np.abs(ours["body_ang_vel_w"][1:n - 2, 0] - converter.motion_base_ang_vels.numpy()[1:n - 2]).max() <= 2e-4
    names = ("pelvis", "torso_link", "left_wrist_yaw_link", "right_ankle_roll_link")
    import torch

    loader = _mjlab_class("tasks/tracking/mdp/commands.py", "MotionLoader")(
        str(npz_out.out / f"{clip.clip_id}.npz"), torch.tensor([robot.body_index(b) for b in names]))
    assert loader.time_step_total == len(ours["joint_pos"])
    assert np.array_equal(loader.body_pos_w.numpy(), ours["body_pos_w"][:, [robot.body_index(b) for b in names]])


def test_csv_and_gmr_read_back_to_the_same_qpos(robot, tmp_path):
    clip = _clip(robot)
    qpos = clip.motions[0].qpos
    export_clips([clip], tmp_path / "csv", ExportConfig("csv"), robot)
    assert np.array_equal(read_csv(tmp_path / "csv" / f"{clip.clip_id}.csv"), qpos)
    export_clips([clip], tmp_path / "gmr", ExportConfig("gmr"), robot)
    with open(tmp_path / "gmr" / f"{clip.clip_id}.pkl", "rb") as handle:
        motion = pickle.load(handle)  # the test reads it as GMR does; the toolkit never unpickles
    assert set(motion) == {"fps", "root_pos", "root_rot", "dof_pos", "local_body_pos", "link_body_list"}
    assert motion["fps"] == 30 and isinstance(motion["fps"], int)
    back = np.hstack([motion["root_pos"], motion["root_rot"][:, [3, 0, 1, 2]], motion["dof_pos"]])
    assert np.array_equal(back, qpos)
    rebuilt = gmr_motion(qpos, 30, robot)["local_body_pos"]
    assert np.array_equal(motion["local_body_pos"], rebuilt)
    assert np.abs(motion["local_body_pos"][:, 0]).max() == 0.0 and motion["link_body_list"][0] == "pelvis"


def test_export_writes_speech_manifest_and_same_bytes(robot, tmp_path):
    clip = _clip(robot)
    report = export_clips([clip], tmp_path / "a", ExportConfig("mjlab"), robot, {"kind": "test"})
    samples, rate = sf.read(tmp_path / "a" / f"{clip.clip_id}.wav", dtype="float32")
    assert rate == 16000 and np.array_equal(samples, clip.audio)
    record = json.loads((tmp_path / "a" / f"{clip.clip_id}.json").read_text())
    assert record["words"][1] == {"text": "robot", "start": 0.6, "end": 1.2}
    assert record["source_frames"] == {"start": 30, "end": 105, "fps": 30.0} and record["transcript"] == "hello robot"
    assert record["robot"] == {"name": ROBOT_NAME, "asset_sha256": robot.asset.sha256}
    assert record["export_config"]["format"] == "mjlab" and record["motions"][0]["fps"] == 50.0
    manifest = json.loads((tmp_path / "a" / EXPORT_MANIFEST).read_text())
    for entry in manifest["files"]:
        assert file_sha256(tmp_path / "a" / entry["path"]) == entry["sha256"]
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == sorted(report.files)
    replay = replay_mjlab(tmp_path / "a" / f"{clip.clip_id}.npz", robot)
    assert replay.max_deviation_m <= 1e-6 and replay.fps == 50.0
    export_clips([clip], tmp_path / "b", ExportConfig("mjlab"), robot, {"kind": "test"})
    assert all((tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in report.files)


def test_bad_input_is_refused_and_leaves_nothing(robot, tmp_path):
    clip = _clip(robot)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    with pytest.raises(ExportError, match="--out: .* not empty"):
        export_clips([clip], tmp_path / "full", ExportConfig("csv"), robot)
    export_clips([clip], tmp_path / "full", ExportConfig("csv"), robot, overwrite=True)
    assert not (tmp_path / "full" / "keep.txt").exists()
    for bad in ({"fps": 0}, {"fps": -5.0}, {"samples": 0}):
        with pytest.raises(ExportError, match="--fps|--samples"):
            ExportConfig("mjlab", **bad)
    with pytest.raises(ExportError, match="--format"):
        ExportConfig("bvh")
    with pytest.raises(ExportError, match="--fps: the csv format"):
        export_clips([clip], tmp_path / "c", ExportConfig("csv", fps=50), robot)
    with pytest.raises(ExportError, match="at least 3"):  # the second clip fails: nothing of the first is left
        export_clips([clip, _clip(robot, "1_a_0_1_1-000002", frames=2)], tmp_path / "d", ExportConfig("mjlab", fps=30),
                     robot)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]
    assert set(FORMATS) == {"mjlab", "csv", "gmr"}


def test_submission_with_fewer_samples_than_asked_is_refused(tmp_path, robot):
    from beat2g1.robot import JOINT_NAMES
    from benchmark.export_source import open_for_export, submission_samples
    from benchmark.submission import SubmissionInfo, write_submission

    info = SubmissionInfo(method="m", authors=("t",), robot=ROBOT_NAME, joint_order=JOINT_NAMES, fps=30,
                          representation="qpos", samples_per_input=2, seeds=(0, 1), training_data="none")
    write_submission(tmp_path / "s", info, {"1_a_0_1_1-000000": [_gesture(robot)] * 2})
    submission = open_for_export(tmp_path / "s")
    assert submission_samples(submission, "all") == 2 and submission_samples(submission, 1) == 1
    with pytest.raises(ExportError, match="--samples: asked for 3"):
        submission_samples(submission, 3)
