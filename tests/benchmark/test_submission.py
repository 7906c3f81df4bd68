"""The submission format and validator: exact round trips, and every mistake of a bad folder reported at once."""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from beat2g1.beat2 import Audio, Beat2Motion, Word, save_motion
from beat2g1.dataset import DatasetClip, build_manifest, open_dataset, write_manifest, write_shards
from beat2g1.motion import RobotMotion, encode
from beat2g1.retarget import default_config
from beat2g1.robot import JOINT_NAMES
from benchmark.submission import (
    REPRESENTATIONS,
    SCHEMA_PATH,
    SampleError,
    Submission,
    SubmissionFormatError,
    check_entry_name,
    check_info_fields,
    load_submission_info,
    open_submission,
    read_npy,
    retarget_record,
    validate,
)

SPEAKERS = ("scott", "wayne")
VAL = (1, 3, 4)  # clip indices of the val split (speaker wayne)


def make_clip(robot, index: int, speaker: str, split: str, frames: int) -> DatasetClip:
    """A G1 trajectory: standing pose plus small sinusoids, a slow walk and turn; a sine tone for audio."""
    t = np.arange(frames)[:, None] / 30.0
    phase = 0.3 * index + np.arange(robot.joint_lower.size)[None, :] * 0.1
    q = robot.standing_joint_positions + 0.05 * np.sin(2 * np.pi * 0.7 * t + phase)
    q = np.clip(q, robot.joint_lower, robot.joint_upper)
    root_pos = robot.standing_root_position + np.concatenate([0.1 * t, 0.02 * np.sin(t), 0.0 * t], axis=1)
    yaw = 0.2 * t[:, 0] + 0.1 * index
    quat = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    qpos = np.concatenate([root_pos, quat, q], axis=1)
    samples = 0.3 * np.sin(2 * np.pi * 220 * np.arange(frames * 16000 // 30) / 16000)
    take = f"{index % 3 + 1}_{speaker}_0_{index + 1}_{index + 1}"
    return DatasetClip(
        clip_id=f"{take}_{index:03d}", speaker=speaker, take=take, emotion="neutral", split=split,
        start_frame=0, end_frame=frames, transcript="hello", words=(Word("hello", 0.1, 0.4),),
        audio=Audio(samples.astype(np.float32), 16000), frames39=encode(root_pos, quat, q), qpos=qpos,
        filter_stats={"kept": True}, provenance={"source": f"{take}.npz"},
    )


@pytest.fixture(scope="module")
def dataset(robot, tmp_path_factory):
    clips = [make_clip(robot, i, SPEAKERS[i in VAL], "val" if i in VAL else "train", 30 + 5 * i) for i in range(5)]
    out = tmp_path_factory.mktemp("ds")
    shards = write_shards(clips, out, 2**30, row_group_rows=16)
    manifest = build_manifest(
        out, shards, dataset_version="test-1", code_version="0.1.0", robot_asset_sha256="a" * 64,
        body_model_sha256="b" * 64, stage_configs={}, split={"kind": "speaker_held_out", "val_speakers": ["wayne"]},
    )
    write_manifest(out, manifest)
    return open_dataset(out)


def info(**changes) -> dict:
    data = {
        "format_version": 1, "method": "Test method", "authors": ["A. Author"], "url": "https://example.org",
        "robot": "unitree_g1_29dof", "joint_order": list(JOINT_NAMES), "fps": 30, "representation": "frames39",
        "samples_per_input": 2, "seeds": [0, 1], "training_data": "BEAT2 English train split",
        "hardware": "laptop CPU", "runtime": {"ms_per_frame": 1.5, "peak_ram_mib": 300.0},
    }
    data.update(changes)
    return {k: v for k, v in data.items() if v is not None}


def write_info(folder: Path, data: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "submission.json").write_text(json.dumps(data))


def reference_array(clip: DatasetClip, representation: str) -> np.ndarray:
    if representation == "qpos":
        return clip.qpos
    return encode(clip.qpos[:, :3], clip.qpos[:, 3:7], clip.qpos[:, 7:])


def write_reference_submission(folder: Path, dataset, representation: str, samples: int = 2) -> None:
    write_info(folder, info(representation=representation, samples_per_input=samples,
                            seeds=list(range(samples))))
    for clip in dataset.split("val"):
        (folder / "motions" / clip.clip_id).mkdir(parents=True)
        for k in range(samples):
            np.save(folder / "motions" / clip.clip_id / f"{k}.npy", reference_array(clip, representation))


def assert_same_motion(motion: RobotMotion, qpos: np.ndarray) -> None:
    np.testing.assert_allclose(motion.root_pos, qpos[:, :3], atol=1e-9, rtol=0)
    signs = np.sign(np.sum(motion.root_quat_wxyz * qpos[:, 3:7], axis=1, keepdims=True))
    np.testing.assert_allclose(motion.root_quat_wxyz * signs, qpos[:, 3:7], atol=1e-9, rtol=0)
    np.testing.assert_allclose(motion.q, qpos[:, 7:], atol=1e-12, rtol=0)


@pytest.mark.parametrize("representation", ["frames39", "qpos"])
def test_reference_submission_is_valid_and_loads_back_exactly(dataset, tmp_path, representation):
    write_reference_submission(tmp_path, dataset, representation)
    report = validate(tmp_path, dataset, min_samples_for_mm=2)
    assert report.ok and report.errors == [] and report.warnings == [], report.to_text()
    assert report.checked_files == 6 and report.exit_code == 0 and report.summary().startswith("OK")
    submission = open_submission(tmp_path)
    assert isinstance(submission, Submission) and submission.info.representation == representation
    val = dataset.split("val")
    assert submission.clip_ids == val.clip_ids
    for clip in val:
        for k in range(2):
            motion = submission.load_sample(clip.clip_id, k, reference=clip)
            assert motion.fps == 30.0 and motion.num_frames == clip.num_frames
            assert_same_motion(motion, clip.qpos)
    with pytest.raises(SampleError, match="no sample 5"):
        submission.sample_path(val.clip_ids[0], 5)
    # The default MM requirement (20 samples) only warns.
    warned = validate(tmp_path, dataset)
    assert warned.ok and [w.code for w in warned.warnings] == ["W_TOO_FEW_FOR_MM"]
    assert "MM cannot be computed" in warned.warnings[0].message


def test_info_round_trip_and_errors(tmp_path):
    write_info(tmp_path, info())
    loaded = load_submission_info(tmp_path)
    assert loaded.to_dict() == info() and loaded.suffix == ".npy" and loaded.runtime.ms_per_frame == 1.5
    write_info(tmp_path, info(fps=25, robot="h1", seeds="0"))
    with pytest.raises(SubmissionFormatError) as caught:
        load_submission_info(tmp_path)
    assert {i.field for i in caught.value.issues} == {"fps", "robot", "seeds"}
    (tmp_path / "submission.json").write_text("{not json")
    with pytest.raises(SubmissionFormatError, match="not valid JSON: .* line 1"):
        load_submission_info(tmp_path)


def test_entry_names():
    for name in ("..", "../x", "/etc/passwd", "a/b", "a\\b", ".hidden", "x..y", ""):
        assert check_entry_name(name) is not None, name
    assert check_entry_name("2_scott_0_1_1_000") is None and check_entry_name("0.npy") is None


def test_schema_file_and_python_checks_agree():
    schema = json.loads(SCHEMA_PATH.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert set(schema["required"]) == {k for k in info() if k not in ("url", "hardware", "runtime")}
    assert set(schema["properties"]) == set(info())
    assert schema["properties"]["joint_order"]["const"] == list(JOINT_NAMES)
    assert tuple(schema["properties"]["representation"]["enum"]) == REPRESENTATIONS
    assert schema["properties"]["fps"]["const"] == 30 and schema["properties"]["format_version"]["const"] == 1
    cases = [info(), info(url=None, hardware=None, runtime=None), info(fps=25), info(fps=30.0), info(robot="h1"),
             info(joint_order=list(reversed(JOINT_NAMES))), info(joint_order=list(JOINT_NAMES[:28])),
             info(representation="bvh"), info(samples_per_input=0), info(samples_per_input=True),
             info(samples_per_input=2.5), info(seeds=[0, "1"]), info(training_data=""), info(method=""),
             info(authors=[]), info(url="ftp://x"), info(format_version=2), info(hardware=3),
             info(runtime={"ms_per_frame": -1}), info(runtime={"gpu": "x"}), info(extra=1),
             info(training_data=None), [1, 2]]
    python_verdicts = [not check_info_fields(case) for case in cases]
    assert python_verdicts[:2] == [True, True] and python_verdicts[3] and not any(python_verdicts[4:])
    jsonschema = pytest.importorskip("jsonschema")
    validator = jsonschema.Draft202012Validator(schema)
    assert [validator.is_valid(case) for case in cases] == python_verdicts


def save_pickled(path: Path) -> None:
    np.save(path, np.array([{"evil": 1}, None], dtype=object), allow_pickle=True)


def test_a_folder_with_a_dozen_mistakes_reports_every_one(dataset, robot, tmp_path, monkeypatch):
    val = dataset.split("val")
    v0, v1 = val[val.clip_ids[0]], val[val.clip_ids[1]]  # the third val clip is not submitted
    train_id = dataset.split("train").clip_ids[0]
    order = list(JOINT_NAMES)
    order[3], order[4] = order[4], order[3]
    data = info(fps=25, robot="unitree_h1", joint_order=order, samples_per_input=4, seeds=[0, 1, 2, 3], extra=True,
                training_data=None)
    write_info(tmp_path, data)
    motions = tmp_path / "motions"
    d0, d1 = motions / v0.clip_id, motions / v1.clip_id
    for d in (d0, d1, motions / "9_nobody_0_9_9_000", motions / train_id, motions / "..evil"):
        d.mkdir(parents=True)
    good0 = reference_array(v0, "frames39")
    np.save(d0 / "0.npy", good0[:-5])  # 5 frames short: a warning only
    np.save(d0 / "1.npy", good0[:, :38])  # (T, 38)
    nan = good0.copy()
    nan[4, 12] = np.nan
    np.save(d0 / "2.npy", nan)
    np.save(d0 / "3.npy", np.zeros(good0.shape, dtype=np.int64))  # non-float dtype
    np.save(d0 / "4.npy", good0)  # k outside 0..3
    np.save(d0 / "x.npy", good0)  # not an integer
    np.save(d0 / "01.npy", good0)  # not a canonical integer
    np.save(d0 / "..0.npy", good0)  # '..' in a name
    good1 = reference_array(v1, "frames39")
    elbow = JOINT_NAMES.index("left_elbow_joint")
    past = good1.copy()
    past[7:, 10 + elbow] = robot.joint_upper[elbow] + 0.5
    np.save(d1 / "0.npy", past)
    save_pickled(d1 / "1.npy")  # an object array: would need unpickling
    os.symlink(d1 / "0.npy", d1 / "2.npy")  # a symlink; k = 2 is then missing
    (d1 / "3.npy").write_bytes(pickle.dumps({"not": "npy"}))  # a plain pickle, not an npy file
    np.save(motions / "9_nobody_0_9_9_000" / "0.npy", good0)
    (motions / "README.txt").write_text("stray")
    os.symlink(d0, motions / "linked_clip")

    def refuse(*args, **kwargs):
        raise AssertionError("the validator unpickled something")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    report = validate(tmp_path, dataset)

    assert not report.ok and report.exit_code == 1
    found = {(i.code, Path(i.path).name, i.field) for i in report.errors}
    expected = {
        ("E_INFO_FIELD", "submission.json", "fps"),
        ("E_INFO_FIELD", "submission.json", "robot"),
        ("E_INFO_FIELD", "submission.json", "joint_order"),
        ("E_INFO_FIELD", "submission.json", "extra"),
        ("E_INFO_FIELD", "submission.json", "training_data"),
        ("E_UNKNOWN_CLIP", "9_nobody_0_9_9_000", "clip_id"),
        ("E_UNKNOWN_CLIP", train_id, "clip_id"),
        ("E_PATH", "..evil", "name"),
        ("E_PATH", "..0.npy", "name"),
        ("E_PATH", "2.npy", "name"),  # the symlink
        ("E_PATH", "linked_clip", "name"),
        ("E_NAME", "README.txt", "name"),
        ("E_NAME", "x.npy", "name"),
        ("E_NAME", "01.npy", "name"),
        ("E_SAMPLE_INDEX", "4.npy", "name"),
        ("E_SHAPE", "1.npy", "shape"),
        ("E_NONFINITE", "2.npy", "values"),
        ("E_DTYPE", "3.npy", "dtype"),
        ("E_JOINT_LIMIT", "0.npy", "q"),
        ("E_READ", "1.npy", "dtype"),  # the object array
        ("E_READ", "3.npy", "file"),  # the plain pickle
        ("E_MISSING_SAMPLE", v1.clip_id, "samples"),
    }
    assert found == expected, report.to_text()
    assert len(report.errors) == len(expected)
    by_code = {i.code: i for i in report.errors}
    assert "first at frame 4" in by_code["E_NONFINITE"].message
    limit = by_code["E_JOINT_LIMIT"].message
    assert "left_elbow_joint at frame 7" in limit and "past it by 0.5000" in limit
    order_issue = next(i for i in report.errors if i.field == "joint_order")
    assert "position 3 is 'left_ankle_pitch_joint'" in order_issue.message
    assert "split 'train'" in next(i.message for i in report.errors if Path(i.path).name == train_id)
    assert "k = 2" in by_code["E_MISSING_SAMPLE"].message
    warnings = {(i.code, Path(i.path).name) for i in report.warnings}
    assert warnings == {("W_TOO_FEW_FOR_MM", "submission.json"), ("W_PARTIAL_COVERAGE", "motions"),
                        ("W_LENGTH", "0.npy")}
    assert any("partial coverage: 2 of 3 clips" in i.message for i in report.warnings)
    text = report.to_text()
    assert all(issue.path in text and issue.message in text for issue in report.errors + report.warnings)
    assert text.splitlines()[-1] == report.summary() and report.summary().startswith("INVALID: 22 error(s)")
    assert report.to_dict()["ok"] is False


def test_missing_pieces_are_reported(dataset, tmp_path):
    report = validate(tmp_path, dataset)
    assert {i.code for i in report.errors} == {"E_INFO_MISSING", "E_NO_CLIPS"}
    assert [i.code for i in validate(tmp_path / "nope", dataset).errors] == ["E_PATH"]
    write_reference_submission(tmp_path, dataset, "qpos")
    assert [i.code for i in validate(tmp_path, dataset, split="test").errors] == ["E_SPLIT"]


def test_qpos_quaternions_and_read_npy(dataset, tmp_path):
    write_reference_submission(tmp_path, dataset, "qpos", samples=1)
    clip_id = dataset.split("val").clip_ids[0]
    path = tmp_path / "motions" / clip_id / "0.npy"
    bad = read_npy(path).copy()
    bad[3, 3:7] *= 1.1
    np.save(path, bad)
    report = validate(tmp_path, dataset, min_samples_for_mm=1)
    assert [i.code for i in report.errors] == ["E_QUATERNION"] and "first at frame 3" in report.errors[0].message
    save_pickled(path)
    with pytest.raises(SubmissionFormatError, match="without pickle"):
        read_npy(path)


class FakeRetargeter:
    """Stands in for beat2g1.retarget.Retargeter (no SMPL-X body model in the tests): a standing robot."""

    def __init__(self, robot):
        self.robot, self.config, self.calls = robot, default_config(), 0

    def __call__(self, motion: Beat2Motion):
        self.calls += 1
        qpos = np.repeat(self.robot.standing_qpos[None], motion.num_frames, axis=0)
        return type("Result", (), {"motion": RobotMotion.from_qpos(qpos)})()


def test_smplx_submission(dataset, robot, tmp_path):
    write_info(tmp_path, info(representation="smplx", samples_per_input=1, seeds=[0]))
    val = dataset.split("val")
    for i, clip in enumerate(val):
        (tmp_path / "motions" / clip.clip_id).mkdir(parents=True)
        frames = clip.num_frames
        motion = Beat2Motion(poses=np.zeros((frames, 165), np.float32), trans=np.zeros((frames, 3)),
                             betas=np.zeros(300, np.float32), expressions=np.zeros((frames, 100)),
                             mocap_frame_rate=30, model="smplx2020", gender="neutral")
        path = tmp_path / "motions" / clip.clip_id / "0.npz"
        if i == 2:
            np.savez(path, poses=np.zeros((frames, 165), np.float32))  # keys missing
        else:
            save_motion(path, motion)
    np.save(tmp_path / "motions" / val.clip_ids[0] / "1.npy", np.zeros((3, 39)))  # wrong suffix for smplx
    report = validate(tmp_path, dataset, min_samples_for_mm=1)
    assert {(i.code, Path(i.path).name) for i in report.errors} == {("E_SMPLX", "0.npz"), ("E_NAME", "1.npy")}
    submission = open_submission(tmp_path)
    with pytest.raises(ValueError, match="needs a Retargeter"):
        submission.load_sample(val.clip_ids[0], 0)
    retargeter = FakeRetargeter(robot)
    loaded = submission.load_sample(val.clip_ids[0], 0, retargeter=retargeter)
    assert loaded.num_frames == val[val.clip_ids[0]].num_frames and retargeter.calls == 1
    record = retarget_record(retargeter)
    assert record["preset"] == "default" and len(record["config_sha256"]) == 64
    assert record["robot_asset_sha256"] == robot.asset.sha256
    json.dumps(record, default=str)


def test_validate_command(dataset, tmp_path, capsys):
    from beat2g1.cli import main

    folder = tmp_path / "good"
    write_reference_submission(folder, dataset, "frames39")
    assert main(["validate", str(folder), "--dataset", str(dataset.root)]) == 0
    bad = tmp_path / "bad"
    write_reference_submission(bad, dataset, "qpos")
    write_info(bad, info(fps=25))
    assert main(["validate", str(bad), "--dataset", str(dataset.root)]) == 1
    assert "fps" in capsys.readouterr().out
