"""SMPL-X parameter files: PHUMA fixture, AMASS / smplx-package / BEAT2 layouts, exact Z-up conversion, resampling,
and typed errors naming the file, the field and the fix."""

import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.beat2 import Beat2Error, Beat2Motion, save_motion
from beat2g1.errors import FieldError
from beat2g1.smplx import (
    ConventionError,
    NonFiniteParamsError,
    ParamsFileError,
    ParamsRateError,
    find_params_files,
    joint_fk,
    load_body_model,
    load_params,
    resample,
    rest_joints,
    speaker_of,
    write_standin_body_model,
    z_up_to_y_up,
)

PHUMA = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"
PHUMA_SHA256 = "cd67d75d9610c4ccd07306985af9a59872f8e2359c006bf69b6d8ef3d80d2879"


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    return load_body_model(write_standin_body_model(tmp_path_factory.mktemp("body") / "standin.npz"))


def random_poses(frames: int, width: int, seed: int = 0, scale: float = 0.4) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, scale, (frames, width))


def amass_file(path: Path, frames: int = 40, width: int = 156, fps: float | None = 30.0, seed: int = 0,
               rate_key: str = "mocap_framerate", **extra) -> dict:
    rng = np.random.default_rng(seed + 1)
    data = {"poses": random_poses(frames, width, seed), "trans": np.array([0.1, -0.2, 0.9]) + rng.normal(0, 0.05,
            (frames, 3)), "betas": rng.normal(0.0, 0.5, 16), "gender": np.array("female")}
    if fps is not None:
        data[rate_key] = np.array(fps)
    data.update(extra)
    np.savez(path, **data)
    return data


def smplx_file(path: Path, frames: int = 30, seed: int = 0, **extra) -> dict:
    rng = np.random.default_rng(seed)
    data = {"transl": rng.normal(0.0, 0.1, (frames, 3)) + [0.0, 1.3, 0.0],
            "global_orient": rng.normal(0.0, 0.3, (frames, 3)),
            "body_pose": rng.normal(0.0, 0.3, (frames, 21, 3)), "betas": rng.normal(0.0, 0.5, (1, 10))}
    data.update(extra)
    np.savez(path, **{key: value for key, value in data.items() if value is not None})
    return data


def test_phuma_fixture_is_a_standing_human_at_30_fps(body):
    assert hashlib.sha256(PHUMA.read_bytes()).hexdigest() == PHUMA_SHA256
    raw = np.load(PHUMA)
    motion, source = load_params(PHUMA)
    assert (source.format, source.up_axis, source.up_axis_from) == ("phuma-npy", "y", "file format")
    assert (source.source_fps, source.fps_from, source.frames, source.source_frames) == (30.0, "file format", 146, 146)
    assert (source.joint_layout, source.zeroed, source.betas_from) == ("body-22", ("jaw", "eyes", "hands"),
                                                                        "neutral (missing)")
    assert source.sha256 == PHUMA_SHA256 and not source.resampled
    assert motion.poses.shape == (146, 165) and motion.poses.dtype == np.float32
    assert motion.trans.dtype == np.float64 and motion.mocap_frame_rate == 30
    assert motion.betas.dtype == np.float32 and np.array_equal(motion.betas, np.zeros(10))
    assert motion.expressions.shape == (146, 100) and not motion.expressions.any()
    # Native rate: the file's values, bit for bit; jaw, eyes and hands zero.
    assert np.array_equal(motion.poses[:, :66], raw[:, 3:69]) and not motion.poses[:, 66:].any()
    assert np.array_equal(motion.trans, raw[:, :3].astype(np.float64))
    json.dumps(source.to_dict())
    # FK through the stand-in (Y-up): trans y is ~1.35 m, the pelvis joint (J0 + trans) ~1.0 m, the lowest joint
    # (ankle / toe base) a few cm above y = 0, the head ~1.6 m: upright, on a floor near y = 0.
    fk = joint_fk(rest_joints(body, motion.betas), motion.poses, motion.trans, z_up=False)
    assert np.all(np.abs(motion.trans[:, 1] - 1.35) < 0.05)
    assert np.all((fk.positions[:, 0, 1] > 0.95) & (fk.positions[:, 0, 1] < 1.06))
    assert np.all((fk.positions[..., 1].min(axis=1) > 0.0) & (fk.positions[..., 1].min(axis=1) < 0.12))
    assert np.all(fk.positions[:, 15, 1] > 1.5)  # head above everything but the eyes


def test_z_up_to_y_up_matches_fk_in_the_original_frame(body):
    rng = np.random.default_rng(3)
    betas = rng.normal(0.0, 1.0, 16)
    rest = rest_joints(body, betas)
    poses, trans = random_poses(25, 165, seed=4), rng.normal(0.0, 0.5, (25, 3))
    converted = poses.copy()
    converted[:, :3], trans_y = z_up_to_y_up(poses[:, :3], trans, rest[0])
    mine = joint_fk(rest, converted, trans_y, z_up=True)
    reference = joint_fk(rest, poses, trans, z_up=False)  # the original, in its own Z-up world
    np.testing.assert_allclose(mine.positions, reference.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine.rotations, reference.rotations, rtol=0, atol=1e-9)
    # The naive conversion (rotating trans instead of trans + J0) is off by (I - R) J0, decimetres.
    naive = joint_fk(rest, converted, trans @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]), z_up=True)
    assert np.abs(naive.positions - reference.positions).max() > 0.1


def test_amass_smplh_file_is_converted_exactly(tmp_path, body):
    data = amass_file(tmp_path / "walk_poses.npz")
    motion, source = load_params(tmp_path / "walk_poses.npz", body_model=body)
    assert (source.format, source.up_axis, source.up_axis_from, source.joint_layout) == ("amass-npz", "z",
                                                                                         "file format", "smplh-52")
    assert (source.zeroed, source.betas_from, source.num_betas, source.fps_from) == (("jaw", "eyes"), "file", 16,
                                                                                    "file")
    assert motion.gender == "female" and motion.betas.dtype == np.float32 and motion.betas.size == 16
    poses = motion.poses.astype(np.float64)
    assert np.array_equal(motion.poses[:, 75:], data["poses"][:, 66:].astype(np.float32))  # hands moved over
    assert not motion.poses[:, 66:75].any() and np.array_equal(motion.poses[:, 3:66],
                                                               data["poses"][:, 3:66].astype(np.float32))
    original = np.zeros((40, 165))
    original[:, :66], original[:, 75:] = data["poses"][:, :66], data["poses"][:, 66:]
    rest = rest_joints(body, motion.betas)
    mine = joint_fk(rest, poses, motion.trans, z_up=True)
    reference = joint_fk(rest, original, data["trans"], z_up=False)
    # float32 poses (BEAT2's dtype) are the only rounding: ~1e-7 rad on ~1 m levers.
    np.testing.assert_allclose(mine.positions, reference.positions, rtol=0, atol=2e-6)


def test_z_up_needs_the_body_model_and_the_flag_must_agree(tmp_path, body):
    amass_file(tmp_path / "a.npz")
    with pytest.raises(ConventionError, match=r"a\.npz: up axis: is Z-up.*Fix: pass body_model="):
        load_params(tmp_path / "a.npz")
    with pytest.raises(ConventionError, match="up_axis \\(flag\\).*amass-npz files are Z-up"):
        load_params(tmp_path / "a.npz", up_axis="y", body_model=body)
    with pytest.raises(ConventionError, match="the flag says 60 fps but the file stores 30"):
        load_params(tmp_path / "a.npz", fps=60, body_model=body)
    _, source = load_params(tmp_path / "a.npz", up_axis="z", fps=30, body_model=body)
    assert (source.up_axis_from, source.fps_from) == ("file format", "file")


def test_amass_smplx_layout_and_missing_rate(tmp_path, body):
    data = amass_file(tmp_path / "x.npz", width=165, rate_key="mocap_frame_rate", fps=30)
    motion, source = load_params(tmp_path / "x.npz", body_model=body)
    assert source.joint_layout == "smplx-55" and source.zeroed == ()
    assert np.array_equal(motion.poses[:, 3:], data["poses"][:, 3:].astype(np.float32))
    amass_file(tmp_path / "norate.npz", fps=None)
    with pytest.raises(ConventionError, match="frame rate: is not stored.*Fix: pass the rate with fps=N"):
        load_params(tmp_path / "norate.npz", body_model=body)
    assert load_params(tmp_path / "norate.npz", fps=30, body_model=body)[1].fps_from == "flag"


def test_beat2_npz_is_told_apart(tmp_path):
    frames = 20
    beat2 = Beat2Motion(poses=random_poses(frames, 165).astype(np.float32), trans=np.ones((frames, 3)),
                        betas=np.linspace(0, 1, 300, dtype=np.float32), expressions=np.full((frames, 100), 0.25),
                        mocap_frame_rate=30, model="smplx2020", gender="neutral")
    save_motion(tmp_path / "2_scott_0_1_1.npz", beat2)
    motion, source = load_params(tmp_path / "2_scott_0_1_1.npz")
    assert (source.format, source.up_axis, source.fps_from, source.num_betas) == ("beat2-npz", "y", "file", 300)
    assert np.array_equal(motion.poses, beat2.poses) and np.array_equal(motion.expressions, beat2.expressions)
    assert np.array_equal(motion.betas, beat2.betas) and motion.model == "smplx2020"


def test_smplx_package_layout_needs_both_flags(tmp_path):
    data = smplx_file(tmp_path / "s.npz")
    with pytest.raises(ConventionError, match=r"s\.npz: up axis: cannot be told.*Fix: pass up_axis='y' or 'z'"):
        load_params(tmp_path / "s.npz")
    with pytest.raises(ConventionError, match="frame rate: is not stored"):
        load_params(tmp_path / "s.npz", up_axis="y")
    motion, source = load_params(tmp_path / "s.npz", up_axis="y", fps=30)
    assert (source.format, source.up_axis_from, source.fps_from, source.joint_layout) == ("smplx-npz", "flag", "flag",
                                                                                          "body-22")
    assert np.array_equal(motion.poses[:, 3:66], data["body_pose"].reshape(30, 63).astype(np.float32))
    assert np.array_equal(motion.betas, data["betas"][0].astype(np.float32))
    hands = smplx_file(tmp_path / "h.npz", left_hand_pose=np.full((30, 45), 0.1), right_hand_pose=np.full((30, 15, 3),
                       0.2), fps=np.array(30.0))
    motion, source = load_params(tmp_path / "h.npz", up_axis="y")
    assert (source.joint_layout, source.zeroed, source.fps_from) == ("smplh-52", ("jaw", "eyes"), "file")
    assert np.all(motion.poses[:, 75:120] == np.float32(0.1)) and np.all(motion.poses[:, 120:] == np.float32(0.2))
    assert hands["transl"].shape == (30, 3)
    smplx_file(tmp_path / "j.npz", jaw_pose=np.full((30, 3), 0.3))
    assert load_params(tmp_path / "j.npz", up_axis="y", fps=30)[1].joint_layout == "smplx-55"
    smplx_file(tmp_path / "pca.npz", left_hand_pose=np.zeros((30, 12)))
    with pytest.raises(ParamsFileError, match="left_hand_pose.*PCA.*use_pca=False"):
        load_params(tmp_path / "pca.npz", up_axis="y", fps=30)
    smplx_file(tmp_path / "nobetas.npz", betas=None)
    _, source = load_params(tmp_path / "nobetas.npz", up_axis="y", fps=30)
    assert (source.betas_from, source.num_betas) == ("neutral (missing)", 0)


def test_native_rate_is_bit_identical_and_60_fps_is_every_other_frame(tmp_path):
    poses, trans = random_poses(121, 165, seed=5), np.random.default_rng(6).normal(0, 1, (121, 3))
    same = resample(poses, trans, 30.0)
    assert same[0] is poses and same[1] is trans
    half_poses, half_trans, _ = resample(poses, trans, 60.0)
    assert np.array_equal(half_poses, poses[::2]) and np.array_equal(half_trans, trans[::2])
    data = smplx_file(tmp_path / "sixty.npz", frames=121, mocap_frame_rate=np.array(60.0))
    motion, source = load_params(tmp_path / "sixty.npz", up_axis="y")
    assert (source.source_fps, source.source_frames, source.frames) == (60.0, 121, 61) and source.resampled
    assert np.array_equal(motion.poses[:, 3:66], data["body_pose"].reshape(121, 63)[::2].astype(np.float32))
    assert np.array_equal(motion.trans, data["transl"][::2])


@pytest.mark.parametrize("fps", [100.0, 59.94, 120.0, 24.0])
def test_constant_angular_velocity_resamples_exactly(fps):
    rng = np.random.default_rng(7)
    frames, joints = int(1.3 * fps) + 1, 5
    start = Rotation.from_rotvec(rng.normal(0.0, 1.0, (joints, 3)))
    axes = rng.normal(0.0, 1.0, (joints, 3))
    omega = 2.0 * axes / np.linalg.norm(axes, axis=1, keepdims=True)  # 2 rad/s about a fixed axis per joint

    def at(times):
        rotations = [(start[j] * Rotation.from_rotvec(np.outer(times, omega[j]))).as_rotvec() for j in range(joints)]
        return np.stack(rotations, axis=1).reshape(len(times), -1)

    velocity = np.array([0.3, -0.1, 0.05])
    source_times = np.arange(frames) / fps
    poses, trans, _ = resample(at(source_times), source_times[:, None] * velocity, fps)
    expected_frames = int(np.floor((frames - 1) * 30 / fps + 1e-9)) + 1
    times = np.arange(expected_frames) / 30
    assert poses.shape == (expected_frames, 3 * joints) and times[-1] <= source_times[-1] + 1e-12
    got = Rotation.from_rotvec(poses.reshape(-1, 3))
    angle = (got.inv() * Rotation.from_rotvec(at(times).reshape(-1, 3))).magnitude()
    assert angle.max() < 1e-12
    np.testing.assert_allclose(trans, times[:, None] * velocity, rtol=0, atol=1e-12)


def test_100_fps_lands_on_every_third_output_frame():
    poses, trans = random_poses(101, 165, seed=8), np.random.default_rng(9).normal(0, 1, (101, 3))
    out_poses, out_trans, _ = resample(poses, trans, 100.0)
    assert out_poses.shape == (31, 165)  # 0 ... 30/30 s within the 1 s of source
    assert np.array_equal(out_poses[::3], poses[::10]) and np.array_equal(out_trans[::3], trans[::10])
    # Between samples it is the slerp / lerp at weight 1/3 (frame 1 is at source frame 3.333...).
    weight = 10 / 3 - 3
    np.testing.assert_allclose(out_trans[1], trans[3] + weight * (trans[4] - trans[3]), rtol=0, atol=1e-12)
    a, b = Rotation.from_rotvec(poses[3].reshape(-1, 3)), Rotation.from_rotvec(poses[4].reshape(-1, 3))
    slerp = a * Rotation.from_rotvec((a.inv() * b).as_rotvec() * weight)
    assert ((Rotation.from_rotvec(out_poses[1].reshape(-1, 3)).inv() * slerp).magnitude() < 1e-12).all()


def test_bad_files_raise_typed_errors_naming_file_field_and_fix(tmp_path, body):
    def fails(error, pattern, path, **flags):
        with pytest.raises(error, match=pattern) as caught:
            load_params(path, **flags)
        assert isinstance(caught.value, ParamsFileError) and str(path) in str(caught.value)
        assert isinstance(caught.value, FieldError) and not isinstance(caught.value, Beat2Error)  # not a BEAT2 file
        assert "Fix: " in str(caught.value)
        assert pickle.loads(pickle.dumps(caught.value)).field == caught.value.field  # survives worker processes

    bad = np.load(PHUMA).copy()
    bad[17, 40] = np.nan
    bad[90, 1] = np.inf
    np.save(tmp_path / "nan.npy", bad)
    fails(NonFiniteParamsError, r"transl \(columns 0:3\), body_pose \(columns 6:69\): NaN/inf values in 2 of 146 "
          r"frames \(first bad frame 17\)", tmp_path / "nan.npy")
    data = amass_file(tmp_path / "nan.npz")
    data["trans"][5, 2] = np.nan
    np.savez(tmp_path / "nan.npz", **data)
    fails(NonFiniteParamsError, r"trans: NaN/inf values in 1 of 40 frames \(first bad frame 5\)",
          tmp_path / "nan.npz", body_model=body)
    np.savez(tmp_path / "poses_only.npz", poses=random_poses(10, 156))
    fails(ParamsFileError, "keys: match no supported layout.*the file has poses", tmp_path / "poses_only.npz")
    amass_file(tmp_path / "wide.npz", width=150)
    fails(ParamsFileError, r"poses: expected shape \(T, 156\) or \(T, 165\), got \(40, 150\)", tmp_path / "wide.npz")
    amass_file(tmp_path / "short_trans.npz", trans=np.zeros((39, 3)))
    fails(ParamsFileError, "trans: has 39 frames but the other arrays have 40", tmp_path / "short_trans.npz")
    amass_file(tmp_path / "zero_rate.npz", fps=0.0)
    fails(ParamsRateError, "mocap_framerate: is 0", tmp_path / "zero_rate.npz")
    fails(ParamsRateError, r"fps \(flag\): is -5", PHUMA, fps=-5)
    np.save(tmp_path / "one.npy", bad[:1])
    fails(ParamsFileError, r"frames: the file has 1 frame\(s\); need at least 2", tmp_path / "one.npy")
    np.save(tmp_path / "wrong.npy", np.zeros((10, 72)))
    fails(ParamsFileError, r"array: expected PHUMA's \(T, 69\)", tmp_path / "wrong.npy")
    np.save(tmp_path / "pickled.npy", np.array([{"poses": 1}], dtype=object), allow_pickle=True)
    fails(ParamsFileError, "file: cannot be read as .npy.*pickled object", tmp_path / "pickled.npy")
    (tmp_path / "motion.bvh").write_text("HIERARCHY")
    fails(ParamsFileError, "file name: has suffix '.bvh'", tmp_path / "motion.bvh")
    fails(ParamsFileError, "file: cannot be read", tmp_path / "missing.npz")
    smplx_file(tmp_path / "s.npz")
    fails(ConventionError, r"up_axis \(flag\): is 'x'", tmp_path / "s.npz", up_axis="x", fps=30)


def test_finding_files_and_speakers(tmp_path):
    for name in ("b.npz", "a.npy", "subj1/x.npz", "ds/subj 2/y.npz", ".hidden/z.npz", "notes.txt"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(b"")
    found = find_params_files(tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in found] == ["a.npy", "b.npz", "ds/subj 2/y.npz", "subj1/x.npz"]
    assert [speaker_of(p, tmp_path) for p in found] == ["motions", "motions", "ds_subj 2", "subj1"]
    assert find_params_files(PHUMA) == [PHUMA] and speaker_of(PHUMA, PHUMA) == "motions"
    with pytest.raises(ParamsFileError, match="is neither a file nor a folder"):
        find_params_files(tmp_path / "nope")
