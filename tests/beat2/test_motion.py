"""Motion npz: the real file's keys and dtypes, round trips, and every typed error."""

import os
import zipfile

import numpy as np
import pytest

from beat2g1.beat2 import (
    MOTION_KEYS,
    Beat2Motion,
    FrameRateError,
    MotionFileError,
    NonFiniteFramesError,
    load_motion,
    save_motion,
)


def real_arrays(frames: int = 12, seed: int = 0) -> dict[str, np.ndarray]:
    """Arrays with exactly the keys, shapes and dtypes of a real BEAT2 npz (beat2.md section 4)."""
    rng = np.random.default_rng(seed)
    return {
        "poses": rng.normal(0.0, 0.3, (frames, 165)).astype(np.float32),
        "trans": np.column_stack([rng.normal(0, 0.01, frames), np.full(frames, 1.2), rng.normal(0, 0.01, frames)]),
        "betas": rng.normal(0.0, 1.0, 300).astype(np.float32),
        "expressions": rng.normal(0.0, 0.5, (frames, 100)),
        "mocap_frame_rate": np.array(30, dtype=np.int32),
        "model": np.array("smplx2020"),
        "gender": np.array("neutral"),
    }


def write_real_npz(path, **overrides) -> None:
    """Hand-written npz like the real files: np.savez, uncompressed; ``key=None`` drops a key."""
    arrays = {**real_arrays(), **overrides}
    np.savez(path, **{key: value for key, value in arrays.items() if value is not None})


def make_motion(frames: int = 12, seed: int = 0) -> Beat2Motion:
    arrays = real_arrays(frames, seed)
    return Beat2Motion(poses=arrays["poses"], trans=arrays["trans"], betas=arrays["betas"],
                       expressions=arrays["expressions"], mocap_frame_rate=30, model="smplx2020", gender="neutral")


def test_load_real_format(tmp_path):
    path = tmp_path / "2_scott_0_1_1.npz"
    write_real_npz(path)
    motion = load_motion(path)
    expected = real_arrays()
    assert motion.poses.dtype == np.float32 and motion.poses.shape == (12, 165)
    assert motion.trans.dtype == np.float64 and motion.trans.shape == (12, 3)
    assert motion.betas.dtype == np.float32 and motion.betas.shape == (300,)
    assert motion.expressions.dtype == np.float64 and motion.expressions.shape == (12, 100)
    for key in ("poses", "trans", "betas", "expressions"):
        np.testing.assert_array_equal(getattr(motion, key), expected[key])
    assert motion.mocap_frame_rate == 30 and type(motion.mocap_frame_rate) is int
    assert (motion.model, motion.gender) == ("smplx2020", "neutral")
    assert type(motion.model) is str and type(motion.gender) is str
    assert motion.num_frames == 12 and motion.duration == pytest.approx(0.4)


def test_load_casts_each_key_to_the_beat2_dtype(tmp_path):
    path = tmp_path / "m.npz"
    arrays = real_arrays()
    write_real_npz(path, poses=arrays["poses"].astype(np.float64), trans=arrays["trans"].astype(np.float32),
                   betas=arrays["betas"][:10].astype(np.float64), mocap_frame_rate=np.array(30.0))
    motion = load_motion(path)
    assert (motion.poses.dtype, motion.trans.dtype, motion.betas.dtype) == (np.float32, np.float64, np.float32)
    assert motion.betas.shape == (10,) and motion.mocap_frame_rate == 30


def test_save_writes_exactly_the_beat2_keys_and_dtypes(tmp_path):
    path = tmp_path / "out" / "2_scott_0_1_1.npz"
    motion = make_motion()
    save_motion(path, motion)
    with zipfile.ZipFile(path) as archive:
        assert {info.compress_type for info in archive.infolist()} == {zipfile.ZIP_STORED}
    with np.load(path, allow_pickle=False) as raw:
        assert sorted(raw.files) == sorted(MOTION_KEYS)
        shapes = {key: (raw[key].shape, raw[key].dtype.str) for key in raw.files}
    assert shapes == {
        "poses": ((12, 165), "<f4"), "trans": ((12, 3), "<f8"), "betas": ((300,), "<f4"),
        "expressions": ((12, 100), "<f8"), "mocap_frame_rate": ((), "<i4"), "model": ((), "<U9"),
        "gender": ((), "<U7"),
    }
    back = load_motion(path)
    for key in ("poses", "trans", "betas", "expressions"):
        assert getattr(back, key).dtype == getattr(motion, key).dtype
        np.testing.assert_array_equal(getattr(back, key), getattr(motion, key))
    assert (back.mocap_frame_rate, back.model, back.gender) == (30, "smplx2020", "neutral")
    assert os.listdir(path.parent) == [path.name]  # no temporary file left behind


def test_save_casts_to_beat2_dtypes(tmp_path):
    motion = make_motion()
    loose = Beat2Motion(poses=motion.poses.astype(np.float64), trans=motion.trans.astype(np.float32),
                        betas=motion.betas.astype(np.float64), expressions=motion.expressions,
                        mocap_frame_rate=30, model="smplx2020", gender="neutral")
    save_motion(tmp_path / "m.npz", loose)
    with np.load(tmp_path / "m.npz") as raw:
        assert (raw["poses"].dtype, raw["trans"].dtype, raw["betas"].dtype) == (np.float32, np.float64, np.float32)


def test_save_rejects_invalid_motion_and_keeps_the_old_file(tmp_path):
    path = tmp_path / "m.npz"
    save_motion(path, make_motion())
    before = path.read_bytes()
    bad = make_motion()
    bad.poses[2, 5] = np.nan
    with pytest.raises(NonFiniteFramesError):
        save_motion(path, bad)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["m.npz"]


def test_truncated_npz(tmp_path):
    path = tmp_path / "m.npz"
    write_real_npz(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(MotionFileError, match=r"m\.npz: file: cannot be read as an npz archive"):
        load_motion(path)


@pytest.mark.parametrize("content", [b"", b"not a zip file at all", b"PK\x03\x04garbage"])
def test_unreadable_npz(tmp_path, content):
    path = tmp_path / "m.npz"
    path.write_bytes(content)
    with pytest.raises(MotionFileError):
        load_motion(path)


def test_plain_npy_is_not_an_archive(tmp_path):
    path = tmp_path / "m.npz"
    with open(path, "wb") as handle:
        np.save(handle, np.zeros((3, 165), np.float32))
    with pytest.raises(MotionFileError, match="single .npy array"):
        load_motion(path)


def test_missing_file(tmp_path):
    with pytest.raises(MotionFileError, match="does not exist"):
        load_motion(tmp_path / "nope.npz")


@pytest.mark.parametrize("key", MOTION_KEYS)
def test_missing_key(tmp_path, key):
    path = tmp_path / "m.npz"
    write_real_npz(path, **{key: None})
    with pytest.raises(MotionFileError, match="key missing") as caught:
        load_motion(path)
    assert caught.value.field == key
    assert type(caught.value) is MotionFileError


@pytest.mark.parametrize(("key", "value", "message"), [
    ("poses", np.zeros((12, 162), np.float32), r"expected shape \(T, 165\), got \(12, 162\)"),
    ("poses", np.zeros(165, np.float32), r"expected shape \(T, 165\), got \(165,\)"),
    ("poses", np.zeros((0, 165), np.float32), "no frames"),
    ("poses", np.zeros((12, 165), np.int64), "floating-point"),
    ("trans", np.zeros((11, 3)), r"expected shape \(12, 3\) \(the same T as poses\), got \(11, 3\)"),
    ("expressions", np.zeros((12, 50)), r"expected shape \(12, 100\)"),
    ("betas", np.zeros(5, np.float32), r"B >= 10"),
    ("betas", np.zeros((1, 300), np.float32), r"shape \(1, 300\)"),
    ("mocap_frame_rate", np.array("30"), "single number"),
    ("model", np.array(7), "0-d string"),
    ("gender", np.array(["neutral", "male"]), "0-d string"),
])
def test_wrong_shape_or_kind(tmp_path, key, value, message):
    path = tmp_path / "m.npz"
    write_real_npz(path, **{key: value})
    with pytest.raises(MotionFileError, match=message) as caught:
        load_motion(path)
    assert caught.value.field == key


def test_wrong_frame_rate(tmp_path):
    path = tmp_path / "m.npz"
    write_real_npz(path, mocap_frame_rate=np.array(60, dtype=np.int32))
    with pytest.raises(FrameRateError, match="is 60 fps, expected 30") as caught:
        load_motion(path)
    assert caught.value.field == "mocap_frame_rate"
    assert load_motion(path, expected_fps=60).mocap_frame_rate == 60


def test_nan_frames(tmp_path):
    poses = real_arrays()["poses"]
    poses[3, 7] = np.nan
    poses[9, 0] = np.nan
    expressions = real_arrays()["expressions"]
    expressions[5, 1] = np.inf
    path = tmp_path / "m.npz"
    write_real_npz(path, poses=poses, expressions=expressions)
    with pytest.raises(NonFiniteFramesError, match=r"NaN/inf values in 3 of 12 frames \(first bad frame 3\)") as caught:
        load_motion(path)
    assert caught.value.field == "poses, expressions"
    assert isinstance(caught.value, MotionFileError)


def test_inf_translation(tmp_path):
    trans = real_arrays()["trans"]
    trans[11, 2] = -np.inf
    path = tmp_path / "m.npz"
    write_real_npz(path, trans=trans)
    with pytest.raises(NonFiniteFramesError, match="in 1 of 12 frames \\(first bad frame 11\\)"):
        load_motion(path)


def test_slice():
    motion = make_motion(frames=20)
    part = motion.slice(5, 15)
    assert part.num_frames == 10 and part.duration == pytest.approx(10 / 30)
    np.testing.assert_array_equal(part.poses, motion.poses[5:15])
    np.testing.assert_array_equal(part.trans, motion.trans[5:15])
    np.testing.assert_array_equal(part.expressions, motion.expressions[5:15])
    assert part.betas is motion.betas and part.poses.dtype == np.float32
    assert motion.slice(0, 20).num_frames == 20


@pytest.mark.parametrize(("start", "stop"), [(-1, 5), (5, 5), (6, 5), (0, 21)])
def test_slice_out_of_range(start, stop):
    with pytest.raises(ValueError, match="0 <= start < stop <= 20"):
        make_motion(frames=20).slice(start, stop)
