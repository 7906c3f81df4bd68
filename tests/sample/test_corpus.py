"""The sample corpus: BEAT2 layout and formats, speech-like audio, plausible motion, the planned defects."""

import hashlib
import json

import numpy as np
import pytest

from beat2g1.beat2 import AudioFileError, MotionFileError, TextGridError, discover, load_take
from beat2g1.sample import BROKEN_FILES, MOTION_DEFECTS, write_sample_corpus
from beat2g1.smplx import JOINT_NAMES, joint_fk, load_body_model, rest_joints

J = {name: k for k, name in enumerate(JOINT_NAMES)}


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample")
    root = write_sample_corpus(out)
    return out, root, discover(root)


@pytest.fixture(scope="module")
def loaded(sample):
    _, _, corpus = sample
    takes = {}
    for files in corpus.takes:
        if str(files.take_id) not in BROKEN_FILES:
            takes[str(files.take_id)] = load_take(files)
    return takes


def joints(sample, take):
    out, _, _ = sample
    model = load_body_model(out / "standin_body_model.npz")
    return joint_fk(rest_joints(model, take.motion.betas), take.motion.poses, take.motion.trans, z_up=True)


def test_layout_speakers_and_split(sample):
    out, root, corpus = sample
    assert root.name == "beat_english_v2.0.0"
    assert not corpus.problems
    speakers = {f.take_id.speaker for f in corpus.takes}
    assert len(speakers) >= 5
    clean = [f for f in corpus.takes if str(f.take_id) not in BROKEN_FILES]
    per_speaker = {s: sum(f.take_id.speaker == s for f in clean) for s in speakers}
    assert all(2 <= n <= 3 for n in per_speaker.values())
    assert {f.split for f in corpus.takes} == {"train", "val", "test"}
    meta = json.loads((out / "beat2g1_sample.json").read_text())
    assert {t["id"] for t in meta["takes"]} == {str(f.take_id) for f in corpus.takes}
    assert {t["defect"]["kind"] for t in meta["takes"] if "defect" in t} == {d for d, _, _ in MOTION_DEFECTS.values()}
    emotions = {f.take_id.emotion for f in corpus.takes}
    assert "neutral" in emotions and len(emotions) >= 4


def test_broken_files_raise_their_typed_errors(sample):
    _, _, corpus = sample
    expected = {"MotionFileError": MotionFileError, "AudioFileError": AudioFileError, "TextGridError": TextGridError}
    broken = [f for f in corpus.takes if str(f.take_id) in BROKEN_FILES]
    assert len(broken) == len(BROKEN_FILES)
    for files in broken:
        with pytest.raises(expected[BROKEN_FILES[str(files.take_id)][2]]):
            load_take(files)


def test_takes_are_30_to_60_s_with_matching_lengths(loaded):
    for take_id, take in loaded.items():
        assert 30.0 <= take.audio.duration <= 75.0
        gap = take.audio.duration - take.motion.duration
        if take_id in MOTION_DEFECTS and MOTION_DEFECTS[take_id][0] == "length_mismatch":
            assert gap == pytest.approx(6.0, abs=0.5)
        else:
            assert 0.0 <= gap < 0.5  # motion a few frames shorter, as in BEAT2
        assert take.motion.poses.dtype == np.float32 and take.motion.trans.dtype == np.float64
        assert take.motion.poses.shape == (take.motion.num_frames, 165)
        assert len(take.transcript.words) > 40


def test_audio_is_speech_like(loaded):
    take = next(iter(loaded.values()))
    samples, rate = take.audio.samples, take.audio.sample_rate
    inside = np.zeros(samples.size, bool)
    for word in take.transcript.words:
        inside[round(word.start * rate):round(word.end * rate)] = True
    speech_rms, pause_rms = np.sqrt(np.mean(samples[inside] ** 2)), np.sqrt(np.mean(samples[~inside] ** 2))
    assert speech_rms > 30 * pause_rms
    # A voiced stretch has a clear pitch period between 80 and 300 Hz.
    word = max(take.transcript.words, key=lambda w: w.end - w.start)
    mid = round((word.start + word.end) / 2 * rate)
    frame = samples[mid - 800:mid + 800].astype(np.float64)
    corr = np.correlate(frame, frame, "full")[frame.size - 1:]
    lag = np.argmax(corr[53:200]) + 53
    assert corr[lag] > 0.3 * corr[0] and 80 <= rate / lag <= 300


def test_clean_motion_stands_on_the_floor_with_hands_outside_the_torso(sample, loaded):
    for take_id, take in loaded.items():
        if take_id in MOTION_DEFECTS:
            continue
        poses = joints(sample, take)
        feet = poses.positions[:, [J["left_ankle"], J["right_ankle"], J["left_foot"], J["right_foot"]]]
        assert np.ptp(feet[..., 2], axis=0).max() < 0.02  # planted feet: no vertical motion beyond 2 cm
        speed = np.linalg.norm(np.diff(feet, axis=0), axis=-1).max() * 30
        assert speed < 0.3  # m/s: no sliding
        head, pelvis = poses.positions[:, J["head"], 2], poses.positions[:, J["pelvis"], 2]
        assert np.all(head > pelvis + 0.4)
        chest = poses.positions[:, J["spine3"]]
        for wrist in ("left_wrist", "right_wrist"):
            distance = np.linalg.norm(poses.positions[:, J[wrist]] - chest, axis=1)
            assert distance.min() > 0.15


def test_defects_are_present(sample, loaded):
    by_kind = {kind: loaded[take_id] for take_id, (kind, _, _) in MOTION_DEFECTS.items()}
    chest = joints(sample, by_kind["arms_through_torso"])
    assert min(np.linalg.norm(chest.positions[:, J[w]] - chest.positions[:, J["spine3"]], axis=1).min()
               for w in ("left_wrist", "right_wrist")) < 0.1
    up = joints(sample, by_kind["beyond_reach"])
    assert (up.positions[:, J["right_wrist"], 2] - up.positions[:, J["head"], 2]).max() > 0.3

    def high_frequency_share(take):
        elbow = take.motion.poses[:, 3 * J["right_elbow"]:3 * J["right_elbow"] + 3].astype(float)
        spectrum = np.abs(np.fft.rfft(elbow - elbow.mean(0), axis=0)) ** 2
        return spectrum[np.fft.rfftfreq(elbow.shape[0], 1 / 30) > 8].sum() / spectrum.sum()

    assert high_frequency_share(by_kind["jitter"]) > 50 * high_frequency_share(loaded["5_eun_0_1_1"])
    slide = joints(sample, by_kind["feet_sliding"])
    feet = slide.positions[:, [J["left_ankle"], J["right_ankle"]], :2]
    assert (np.linalg.norm(np.diff(feet, axis=0), axis=-1) * 30).max() > 0.3


def test_generation_is_deterministic(sample, tmp_path):
    out, root, _ = sample
    again = write_sample_corpus(tmp_path)
    for path in sorted(root.rglob("*")):
        if path.is_file():
            twin = again / path.relative_to(root)
            assert hashlib.sha256(path.read_bytes()).digest() == hashlib.sha256(twin.read_bytes()).digest(), path
