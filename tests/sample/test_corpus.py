"""The sample corpus: BEAT2 layout and formats, speech-like audio, motion that behaves like real BEAT2
(measured through the stand-in's FK, the figures of the shared notes' contacts.md §1), the planned defects."""

import csv
import hashlib
import itertools
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1 import beat2
from beat2g1.beat2 import (
    AudioFileError,
    Beat2Error,
    MissingPartnerError,
    MotionFileError,
    TakeId,
    TextGridError,
    discover,
    load_take,
)
from beat2g1.errors import ConfigurationError
from beat2g1.sample import (
    BROKEN_EVERY,
    BROKEN_FILES,
    BROKEN_KINDS,
    FLOOR_OFFSETS,
    MOTION_DEFECTS,
    PHYSICAL_DEFECTS,
    SAMPLE_VERSION,
    CorpusSize,
    SampleConfig,
    break_files,
    write_sample_corpus,
)
from beat2g1.smplx import JOINT_NAMES, joint_fk, load_body_model, rest_joints

J = {name: k for k, name in enumerate(JOINT_NAMES)}
FPS = 30
ANKLES, TOES = [J["left_ankle"], J["right_ankle"]], [J["left_foot"], J["right_foot"]]


@pytest.fixture(scope="module")
def sample(sample_corpus):
    out, root = sample_corpus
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


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def knee_flexion(p: np.ndarray) -> np.ndarray:
    """(T, 2) degrees: 180 - the inner angle between thigh (hip -> knee) and shin (knee -> ankle)."""
    thigh = p[:, [J["left_knee"], J["right_knee"]]] - p[:, [J["left_hip"], J["right_hip"]]]
    shin = p[:, ANKLES] - p[:, [J["left_knee"], J["right_knee"]]]
    cos = (thigh * shin).sum(-1) / np.linalg.norm(thigh, axis=-1) / np.linalg.norm(shin, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


class Measured:
    """One clean take measured through the stand-in FK (Z-up: z is height, x/y horizontal)."""

    def __init__(self, take, positions: np.ndarray, meta: dict, ankle_over_sole: float):
        self.take, self.p, self.meta = take, positions, meta
        self.ankle_over_sole = ankle_over_sole       # rest ankle joint above the rest mesh's soles (m)
        self.base = np.median(self.p[:, ANKLES, 2], axis=0)          # planted ankle heights (2,)
        self.toe_base = np.median(self.p[:, TOES, 2], axis=0)
        self.lift = self.p[:, ANKLES, 2] - self.base                 # (T, 2)
        self.swings = [runs(self.lift[:, k] > 0.02) for k in range(2)]    # real steps; hovers stay below 2 cm
        near_swing = np.zeros((self.p.shape[0], 2), bool)
        for step in meta["motion"]["steps"]:
            k = ["left", "right"].index(step["foot"])
            near_swing[max(round(step["lift"] * FPS) - 10, 0):round(step["land"] * FPS) + 10, k] = True
        self.planted = ~near_swing & (self.lift < 0.01) & (self.p[:, TOES, 2] - self.toe_base < 0.01)
        pelvis = self.p[:, J["pelvis"], 2]
        self.pelvis_smooth = np.median(np.stack([np.roll(pelvis, k) for k in range(-2, 3)]), axis=0)
        self.pelvis_standing = float(np.median(pelvis))


def expected_ground(step_xz) -> np.ndarray:
    """A recorded Y-up ground position (x, z) in the Z-up frame's (x, y)."""
    return np.array([step_xz[0], -step_xz[1]])


@pytest.fixture(scope="module")
def measured(sample, loaded):
    out, _, _ = sample
    model = load_body_model(out / "standin_body_model.npz")
    meta = {t["id"]: t for t in json.loads((out / "beat2g1_sample.json").read_text())["takes"]}
    result = {}
    for take_id, take in loaded.items():
        if take_id in MOTION_DEFECTS:
            continue
        betas = take.motion.betas.astype(np.float64)
        rest = rest_joints(model, betas)
        vertices = model.v_template + model.shapedirs[:, :, :betas.size] @ betas
        positions = joint_fk(rest, take.motion.poses, take.motion.trans, z_up=True).positions
        result[take_id] = Measured(take, positions, meta[take_id], float(rest[J["left_ankle"], 1]
                                                                          - vertices[:, 1].min()))
    assert len(result) == 10
    return result


@pytest.fixture(scope="module")
def twin(tmp_path_factory):
    """The same corpus without mocap artefacts (jitter, glitch), to measure them by difference."""
    out = tmp_path_factory.mktemp("twin")
    root = write_sample_corpus(out, SampleConfig(mocap_artefacts=False))
    return out, {str(f.take_id): f for f in discover(root).takes}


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
        with pytest.raises(expected[BROKEN_KINDS[BROKEN_FILES[str(files.take_id)]][2]]):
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


def test_clean_motion_is_upright_with_hands_outside_the_torso(measured):
    for m in measured.values():
        head, pelvis = m.p[:, J["head"], 2], m.p[:, J["pelvis"], 2]
        assert np.all(head > pelvis + 0.4)
        chest = m.p[:, J["spine3"]]
        for wrist in ("left_wrist", "right_wrist"):
            assert np.linalg.norm(m.p[:, J[wrist]] - chest, axis=1).min() > 0.15


def test_knees_are_near_straight(measured):
    for take_id, m in measured.items():
        flexion = knee_flexion(m.p)
        assert np.percentile(flexion, 5) >= 4.0, take_id
        assert np.percentile(flexion, 95) <= 25.5, take_id
        standing = m.planted.all(axis=1)
        for a, b in runs(m.pelvis_smooth < m.pelvis_standing - 0.02):  # not in (or a second around) the dip
            standing[max(a - FPS, 0):b + FPS] = False
        assert standing.mean() > 0.6
        assert 5.0 <= np.median(flexion[standing]) <= 12.0, take_id
        assert 4.0 <= np.percentile(flexion[standing], 5) and np.percentile(flexion[standing], 95) <= 16.0, take_id


def test_steps_lift_a_foot_and_land_it_elsewhere_with_the_other_planted(measured):
    for take_id, m in measured.items():
        recorded = [s for s in m.meta["motion"]["steps"] if not s["hover"]]
        swings = [(k, a, b) for k in range(2) for a, b in m.swings[k]]
        assert 1 <= len(swings) <= 2 and len(swings) == len(recorded), take_id
        for k, a, b in swings:
            step = min(recorded, key=lambda s: abs((s["lift"] + s["land"]) / 2 - (a + b) / 2 / FPS))
            assert ["left", "right"][k] == step["foot"] and abs((step["lift"] + step["land"]) / 2
                                                                 - (a + b) / 2 / FPS) < 0.1
            assert 0.03 <= m.lift[a:b, k].max() <= 0.15                                   # the ankle lifts
            assert 0.02 <= (m.p[a:b, TOES[k], 2] - m.toe_base[k]).max() <= 0.18           # and the toes
            before = np.median(m.p[a - 12:a - 6, ANKLES[k], :2], axis=0)
            after = np.median(m.p[b + 6:b + 12, ANKLES[k], :2], axis=0)
            assert 0.10 <= np.linalg.norm(after - before) <= 0.30                         # lands elsewhere
            assert np.linalg.norm(after - expected_ground(step["end"])) < 0.01            # where it was asked
            other = m.p[a - 12:b + 12, [ANKLES[1 - k], TOES[1 - k]], :2]
            assert np.ptp(other, axis=0).max() < 0.01                                     # the other stays put
            # The pelvis is over the stance foot at take-off and over the new support a second after landing.
            lift_frame, land_frame = round(step["lift"] * FPS), round(step["land"] * FPS)
            pelvis = m.p[lift_frame, J["pelvis"], :2]
            ankles = m.p[lift_frame, ANKLES, :2]
            assert np.linalg.norm(pelvis - ankles[1 - k]) < np.linalg.norm(pelvis - ankles[k])
            late = min(land_frame + FPS, m.p.shape[0] - 1)
            centre = m.p[late, ANKLES, :2].mean(axis=0)
            assert np.linalg.norm(m.p[late, J["pelvis"], :2] - centre) < 0.05


def test_hovers_shuffle_a_foot_inside_the_contact_band_and_both_feet_step(measured):
    for take_id, m in measured.items():
        steps = m.meta["motion"]["steps"]
        assert {s["foot"] for s in steps} == {"left", "right"}, take_id      # version 4: both feet step
        hovers = [s for s in steps if s["hover"]]
        assert len(hovers) >= 1 and [s["hover"] for s in steps] == [k % 2 == 1 for k in range(len(steps))]
        for step in hovers:
            k = ["left", "right"].index(step["foot"])
            a, b = round(step["lift"] * FPS), round(step["land"] * FPS)
            assert 0.008 <= m.lift[a:b, k].max() <= 0.02, take_id            # skims the floor, inside the band
            before = np.median(m.p[a - 12:a - 6, ANKLES[k], :2], axis=0)
            after = np.median(m.p[b + 6:b + 12, ANKLES[k], :2], axis=0)
            assert 0.04 <= np.linalg.norm(after - before) <= 0.11               # and travels 5-10 cm
            assert np.linalg.norm(after - expected_ground(step["end"])) < 0.01
            assert np.ptp(m.p[a - 12:b + 12, [ANKLES[1 - k], TOES[1 - k]], :2], axis=0).max() < 0.01


def test_hands_rest_by_the_thighs_in_about_half_the_takes(measured):
    """The wrist's median horizontal distance to its thigh (the hip-knee midpoint) is a hand's width with the
    hands by the thighs, more with the arms hanging forward and out."""
    near = {}
    for take_id, m in measured.items():
        gap = [np.median(np.linalg.norm(m.p[:, J[f"{s}_wrist"], :2] - 0.5 * (m.p[:, J[f"{s}_hip"], :2]
                                                                           + m.p[:, J[f"{s}_knee"], :2]), axis=1))
               for s in ("left", "right")]
        near[take_id] = (m.meta["style"]["hands_by_thighs"], max(gap))
    by_thighs = [gap for resting, gap in near.values() if resting]
    others = [gap for resting, gap in near.values() if not resting]
    assert 3 <= len(by_thighs) <= 8 and others
    assert max(by_thighs) < min(others), near


def test_planted_feet_stay_put(measured):
    for take_id, m in measured.items():
        for k in range(2):
            for joint in (ANKLES[k], TOES[k]):
                speed = np.linalg.norm(np.diff(m.p[:, joint, :2], axis=0), axis=1) * FPS
                planted = m.planted[1:, k] & m.planted[:-1, k]
                assert planted.mean() > 0.8
                assert np.median(speed[planted]) < 0.02 and np.percentile(speed[planted], 95) < 0.04, take_id


def test_pelvis_travels_about_a_metre(measured):
    paths = [np.linalg.norm(np.diff(m.p[:, J["pelvis"], :2], axis=0), axis=1).sum() for m in measured.values()]
    assert 0.5 <= min(paths) and max(paths) <= 1.6
    assert 0.8 <= np.mean(paths) <= 1.2


def test_one_dip_of_about_ten_centimetres_with_the_feet_planted(measured):
    for take_id, m in measured.items():
        low = runs(m.pelvis_smooth < m.pelvis_standing - 0.04)
        assert len(low) == 1, take_id
        a, b = low[0]
        depth = m.pelvis_standing - m.pelvis_smooth[a:b].min()
        assert 0.08 <= depth <= 0.13, take_id
        dip = m.meta["motion"]["dip"]
        assert abs(depth - dip["depth"]) < 0.015 and dip["time"] - 0.5 < a / FPS < dip["time"] + dip["hold"]
        assert m.planted[a:b].all()
        assert np.ptp(m.p[a:b][:, ANKLES + TOES, :2], axis=0).max() < 0.01
        assert knee_flexion(m.p[a:b]).max() > 30.0  # the knees bend


def test_one_glitch_frame_sets_the_lowest_ankle(measured):
    for take_id, m in measured.items():
        z = m.p[:, J["pelvis"], 2]
        spike = z[1:-1] - 0.5 * (z[:-2] + z[2:])
        glitch = m.meta["motion"]["glitch"]
        assert np.flatnonzero(spike < -0.01).tolist() == [glitch["frame"] - 1], take_id  # one frame, lower
        assert 0.018 <= -spike[glitch["frame"] - 1] <= 0.032
        lowest = m.p[:, ANKLES, 2].min(axis=1)
        assert int(np.argmin(lowest)) == glitch["frame"]
        assert 0.018 <= m.base.min() - lowest.min() <= 0.035  # below the median stance height: a biased floor


def test_floor_is_at_zero_except_for_the_offset_takes(measured):
    assert set(FLOOR_OFFSETS) <= set(measured)
    assert any(v > 0 for v in FLOOR_OFFSETS.values()) and any(v < 0 for v in FLOOR_OFFSETS.values())
    for take_id, m in measured.items():
        floor = m.p[:, ANKLES, 2][m.planted] - m.ankle_over_sole
        assert np.median(floor) == pytest.approx(FLOOR_OFFSETS.get(take_id, 0.0), abs=0.003), take_id
        assert m.meta["motion"]["floor_offset_m"] == FLOOR_OFFSETS.get(take_id, 0.0)


def high_frequency_share(q: np.ndarray, cutoff: float = 6.0) -> float:
    """The high_frequency filter's statistic on (T, n) angles: velocity energy share above ``cutoff`` Hz."""
    x = np.diff(q, axis=0) * FPS
    x = (x - x.mean(axis=0)) * np.hanning(x.shape[0])[:, None]
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    return float(power[np.fft.rfftfreq(x.shape[0], 1 / FPS) > cutoff].sum() / power[1:].sum())


def test_mocap_jitter_is_millimetres_and_smooth(sample, measured, twin):
    out, twin_files = twin
    model = load_body_model(out / "standin_body_model.npz")
    for take_id, m in measured.items():
        clean = load_take(twin_files[take_id]).motion
        assert np.array_equal(clean.betas, m.take.motion.betas)
        reference = joint_fk(rest_joints(model, clean.betas), clean.poses, clean.trans, z_up=True).positions
        jitter = m.p[:, :22] - reference[:, :22]
        frame = m.meta["motion"]["glitch"]["frame"]
        others = np.delete(jitter, frame, axis=0)
        rms = np.sqrt((others ** 2).sum(-1).mean())
        assert 0.001 <= rms <= 0.003, take_id
        assert rms == pytest.approx(m.meta["motion"]["noise"]["joint_rms_m"], rel=0.05)
        assert np.abs(others).max() < 0.02
        # The glitch frame: the whole body 2-3 cm lower (each joint give or take its jitter).
        drop = -jitter[frame, :, 2] + np.median(others[..., 2])
        depth = m.meta["motion"]["glitch"]["depth_m"]
        assert abs(np.median(drop) - depth) < 0.002 and np.all(np.abs(drop - depth) < 0.008)
        # Smoothed like optical mocap noise: little velocity energy above 6 Hz, in the noise and in the take.
        angles = m.take.motion.poses[:, 3:66].astype(np.float64)
        assert high_frequency_share(angles - clean.poses[:, 3:66]) < 0.05
        assert high_frequency_share(angles) < 0.05, take_id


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

    assert high_frequency_share(by_kind["jitter"]) > 50 * high_frequency_share(loaded["5_eun_0_95_95"])
    slide = joints(sample, by_kind["feet_sliding"])
    feet = slide.positions[:, [J["left_ankle"], J["right_ankle"]], :2]
    assert (np.linalg.norm(np.diff(feet, axis=0), axis=-1) * 30).max() > 0.3
    relative = slide.positions[:, ANKLES] - slide.positions[:, [J["pelvis"]]]
    assert relative.std(axis=0).max() < 0.01  # the legs stay still relative to the pelvis


def pelvis_ahead(p: np.ndarray) -> np.ndarray:
    """(T,) horizontal distance (m) of the pelvis from the midpoint of the two ankles."""
    return np.linalg.norm(p[:, J["pelvis"], :2] - p[:, ANKLES, :2].mean(axis=1), axis=1)


def wrist_speed(take) -> np.ndarray:
    """(T - 1, 2) angular speed (rad/s) of the left and right wrists' local rotations, frame to frame."""
    rotvec = take.motion.poses.reshape(-1, 55, 3)[:, [J["left_wrist"], J["right_wrist"]]].astype(np.float64)
    turns = Rotation.from_rotvec(rotvec[1:].reshape(-1, 3)).inv() * Rotation.from_rotvec(rotvec[:-1].reshape(-1, 3))
    return turns.magnitude().reshape(-1, 2) * FPS


def test_physical_defects_are_kinematically_clean(sample, loaded, measured):
    """The lean: after its 1.2-1.6 s ramp the pelvis stays 27-36 cm from the ankles' midpoint (clean takes: within
    16 cm, over the stance foot in a step) with both feet planted and the knees near straight.  The flaps: the
    wrist turns at up to 27-29 rad/s frame to frame (clean takes: under 2 rad/s), over 22 rad/s for at most
    3 frames at a time, twice in each of some 30 flaps, and never 1 rad in one frame."""
    by_kind = {kind: take_id for take_id, (kind, _, _) in MOTION_DEFECTS.items()}
    assert max(pelvis_ahead(m.p).max() for m in measured.values()) < 0.16
    lean = joints(sample, loaded[by_kind["sustained_lean"]]).positions
    ahead = pelvis_ahead(lean)[2 * FPS:]
    assert 0.27 <= ahead.min() and ahead.max() <= 0.36
    feet = lean[:, ANKLES + TOES, :2]
    assert np.ptp(feet, axis=0).max() < 0.01                           # no step, no slide: planted throughout
    assert np.percentile(knee_flexion(lean), 95) <= 25.5               # near straight, as in the clean takes
    clean_speed = max(wrist_speed(m.take).max() for m in measured.values())
    assert clean_speed < 2.0
    speed = wrist_speed(loaded[by_kind["fast_wrists"]])
    assert 27.0 <= speed.max() <= 29.0 and speed.max() < 1.0 * FPS   # at most 1 rad per frame
    bursts = runs((speed > 22.0).any(axis=1))
    assert len(bursts) >= 20 and all(b - a <= 3 for a, b in bursts)    # short bursts, many strokes


def test_one_leg_stance_holds_a_foot_up_with_the_pelvis_between_the_feet(sample, loaded):
    """After its 0.8-1 s raise one ankle stays 15-20 cm above its planted spot (clean takes' steps: a 0.45-0.65 s
    swing) while the other foot is planted throughout, and the pelvis stays far from the planted ankle sideways
    (over 6 cm: between the feet, as on two), so the body stands on one foot beside its centre of mass."""
    take = next(t for t, (kind, _, _) in MOTION_DEFECTS.items() if kind == "one_leg_stance")
    p = joints(sample, loaded[take]).positions
    height = p[:, ANKLES, 2] - p[:1, ANKLES, 2]
    raised = int(np.argmax(height[-1]))
    assert 0.15 <= height[FPS:, raised].min() and height[:, raised].max() <= 0.205
    planted = [ANKLES[1 - raised], TOES[1 - raised]]
    assert np.ptp(p[:, planted, :2], axis=0).max() < 0.01
    beside = np.linalg.norm(p[FPS:, J["pelvis"], :2] - p[FPS:, ANKLES[1 - raised], :2], axis=1)
    assert beside.min() > 0.06


def test_traits_and_expectations_are_recorded(sample, measured):
    out, _, _ = sample
    meta = json.loads((out / "beat2g1_sample.json").read_text())
    assert meta["sample_version"] == SAMPLE_VERSION == 5
    defects = {t["id"]: t for t in meta["takes"] if "defect" in t}
    assert {t["defect"]["kind"] for t in defects.values() if t["defect"]["only_that_filter"]} == PHYSICAL_DEFECTS
    lean = next(t["motion"]["lean"] for t in defects.values() if t["defect"]["kind"] == "sustained_lean")
    assert 0.30 <= lean["forward"] <= 0.34 and lean["start"] + lean["rise"] <= 1.6
    raised = next(t["motion"]["raised_foot"] for t in defects.values() if t["defect"]["kind"] == "one_leg_stance")
    assert 0.15 <= raised["height"] <= 0.20 and raised["start"] + raised["rise"] <= 1.0
    expectations = meta["trait_expectations"]
    assert {"knees", "steps", "hover_steps", "hands_by_thighs", "pelvis_travel", "dip", "noise", "glitch",
            "floor_offset", "all"} <= set(expectations)
    assert "foot_contact" in expectations["hover_steps"]["must_not"]
    assert "self_collision" in expectations["hands_by_thighs"]["must_not"]
    assert "foot_contact" in expectations["steps"]["must_not"] and "ground" in expectations["glitch"]["must_not"]
    for m in measured.values():
        motion = m.meta["motion"]
        for step in motion["steps"]:
            hover = step["hover"]
            shortest, longest, lowest, highest = (0.04, 0.11, 0.012, 0.02) if hover else (0.10, 0.30, 0.03, 0.15)
            assert step["lift"] < step["land"] and shortest <= step["length_m"] <= longest
            assert lowest <= step["height"] <= highest
        assert 0.08 <= motion["dip"]["depth"] <= 0.12 and 0.02 <= motion["glitch"]["depth_m"] <= 0.03
        assert {"angle_rad", "trans_m", "smoothing_frames", "joint_rms_m"} <= set(motion["noise"])


def test_generation_is_deterministic(sample, tmp_path):
    """Same bytes for the same config, generated again in another process."""
    out, root, _ = sample
    code = "import sys; from beat2g1.sample import write_sample_corpus; write_sample_corpus(sys.argv[1])"
    subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=True)
    again = tmp_path / root.name
    assert (out / "beat2g1_sample.json").read_bytes() == (tmp_path / "beat2g1_sample.json").read_bytes()
    for path in sorted(root.rglob("*")):
        if path.is_file():
            twin = again / path.relative_to(root)
            assert hashlib.sha256(path.read_bytes()).digest() == hashlib.sha256(twin.read_bytes()).digest(), path


def test_a_scaled_corpus_holds_the_default_corpus_takes_byte_for_byte_and_records_its_size(sample, tmp_path):
    out, root, _ = sample
    assert "size" not in json.loads((out / "beat2g1_sample.json").read_text())  # the default corpus: as before
    small = write_sample_corpus(tmp_path, size=CorpusSize(speakers=1, takes_per_speaker=1))
    written = sorted(p.relative_to(small).as_posix() for p in small.rglob("*") if p.is_file() and p.parent != small)
    assert written == ["smplxflame_30/1_ada_0_1_1.npz", "smplxflame_30/1_ada_0_3_3.npz",
                       "textgrid/1_ada_0_1_1.TextGrid", "textgrid/1_ada_0_3_3.TextGrid",
                       "wave16k/1_ada_0_1_1.wav", "wave16k/1_ada_0_3_3.wav"]  # the take and ada's broken take
    for name in written:
        assert (small / name).read_bytes() == (root / name).read_bytes(), name
    assert (small / "train_test_split.csv").read_text() == "id,type\n1_ada_0_1_1,test\n1_ada_0_3_3,train\n"
    meta = json.loads((tmp_path / "beat2g1_sample.json").read_text())
    assert meta["size"] == {"speakers": 1, "takes_per_speaker": 1} and len(meta["takes"]) == 2


def test_corpus_size_lists_invented_speakers_and_extra_takes_and_refuses_impossible_sizes():
    rows = CorpusSize(speakers=8, takes_per_speaker=5).speaker_rows(SampleConfig().seed)
    assert [(r[0], r[1]) for r in rows] == [(1, "ada"), (2, "bram"), (3, "cleo"), (4, "dario"), (5, "eun"),
                                            (6, "farid"), (7, "gwen"), (8, "hugo")]
    assert rows[0][4] == (1, 2, 65, 4, 5) and rows[7][4] == (1, 2, 73, 4, 5) and rows[7][5] == 73
    assert rows[6][2] and not rows[7][2] and 180 <= rows[6][3] <= 225 and 100 <= rows[7][3] <= 130
    assert CorpusSize(speakers=2, takes_per_speaker=2).speaker_rows(1)[1][4] == (1, 2)
    for bad, flag in (({"speakers": 31}, "--speakers"), ({"takes_per_speaker": 0}, "--takes-per-speaker")):
        with pytest.raises(ConfigurationError, match=flag):
            CorpusSize(**bad)


def test_a_corpus_for_more_hours_holds_the_one_for_fewer():
    """``sample --hours``: at least the hours asked for, within one step of the path, and every take of a smaller
    size's corpus is in a larger one's (the same speakers' same take numbers, so the same bytes)."""
    sizes = [CorpusSize.for_hours(h) for h in (0.05, 0.1, 0.3, 1.0, 3.0)]
    for hours, size in zip((0.05, 0.1, 0.3, 1.0, 3.0), sizes, strict=True):
        assert 3600 * hours <= size.seconds() <= 3600 * hours + 10 * 60.0 * size.speakers / 6
    for small, large in itertools.pairwise(sizes):
        takes = {(row[0], t) for row in large.speaker_rows(SampleConfig().seed) for t in row[4]}
        assert {(row[0], t) for row in small.speaker_rows(SampleConfig().seed) for t in row[4]} < takes
    with pytest.raises(ConfigurationError, match="--hours"):
        CorpusSize.for_hours(0.0)


#: The field each kind's error names (a missing TextGrid: discovery's, on the take's npz).
BROKEN_FIELDS = {"missing_textgrid": "partner files", "nan_poses": "poses", "truncated_wav": "data chunk",
                 "truncated_npz": "file", "mp3_wav": "file header", "malformed_textgrid": "file"}
FOLDERS = {"motion": ("smplxflame_30", ".npz"), "audio": ("wave16k", ".wav"), "textgrid": ("textgrid", ".TextGrid")}


def test_each_kind_of_broken_take_raises_its_typed_error_naming_the_file_field_and_fix(sample, tmp_path):
    """Every kind broken on a copy of one clean take: the reader (or discovery, which pairs the files) raises the
    expected error or a subclass, naming the broken file, the field and a fix."""
    _, root, _ = sample
    tree = tmp_path / root.name
    takes = {kind: f"1_ada_0_{61 + k}_{61 + k}" for k, kind in enumerate(BROKEN_KINDS)}
    for kind, take in takes.items():
        for folder, suffix in FOLDERS.values():
            (tree / folder).mkdir(parents=True, exist_ok=True)
            shutil.copy(root / folder / f"1_ada_0_1_1{suffix}", tree / folder / f"{take}{suffix}")
        break_files(tree, take, kind)
    corpus = discover(tree)
    errors = {p.path.stem: p for p in corpus.problems}
    for files in corpus.takes:
        with pytest.raises(Beat2Error) as caught:
            load_take(files)
        errors[str(files.take_id)] = caught.value
    assert set(errors) == set(takes.values())
    for kind, take in takes.items():
        part, _, expected = BROKEN_KINDS[kind]
        error = errors[take]
        assert isinstance(error, getattr(beat2, expected)), (kind, error)
        assert error.field == BROKEN_FIELDS[kind] and error.fix, (kind, error)
        folder, suffix = FOLDERS[part]
        if kind == "missing_textgrid":
            assert error.path == tree / "smplxflame_30" / f"{take}.npz" and f"{folder}/{take}{suffix}" in error.problem
        else:
            assert error.path == tree / folder / f"{take}{suffix}", kind


def test_broken_takes_grow_with_the_corpus_at_the_stated_rate():
    """One broken take per BROKEN_EVERY clean takes beyond the default corpus's, of every kind in turn; the default
    corpus keeps exactly its three; a larger corpus holds a smaller one's broken takes (same ids, same kinds), whose
    numbers no clean take has at any size."""
    seed = SampleConfig().seed
    assert CorpusSize().broken_takes(seed) == BROKEN_FILES
    sizes = [CorpusSize.for_hours(h) for h in (0.1, 0.3, 0.4, 1.0, 3.0)] + [CorpusSize(30, takes_per_speaker=60)]
    for small, large in itertools.pairwise(sizes):
        assert small.broken_takes(seed).items() < large.broken_takes(seed).items()
    clean = {row[0]: set(row[4]) for row in sizes[-1].speaker_rows(seed)}  # every clean take number, any size
    for size in sizes:
        broken = size.broken_takes(seed)
        beyond = sum(len(row[4]) - (3 if row[0] <= 6 else 0) for row in size.speaker_rows(seed))
        extra = len(broken) - len(BROKEN_FILES.keys() & broken.keys())
        assert abs(extra - beyond / BROKEN_EVERY) <= size.speakers, size   # a third of each speaker's, rounded
        for take in broken:
            take_id = TakeId.parse(take)
            assert take_id.take not in clean[take_id.speaker_id] and take_id.emotion, take
    assert set(CorpusSize.for_hours(0.3).broken_takes(seed).values()) == set(BROKEN_KINDS) - {"truncated_wav"}
    assert set(CorpusSize.for_hours(0.4).broken_takes(seed).values()) == set(BROKEN_KINDS)
    counts = [list(sizes[-1].broken_takes(seed).values()).count(kind) for kind in BROKEN_KINDS]
    assert max(counts) - min(counts) <= 1 and sum(counts) == 3 + 594


def test_a_grown_corpus_records_lists_and_breaks_its_extra_broken_takes_and_only_adds_files(sample, tmp_path):
    """2 speakers x 5 takes: two extra broken takes (a missing TextGrid, a truncated WAV) beside ada's truncated npz,
    each recorded and listed in the split CSV as train; the default corpus's files of both speakers are in it byte for
    byte."""
    _, root, _ = sample
    size = CorpusSize(speakers=2, takes_per_speaker=5)
    grown = write_sample_corpus(tmp_path, size=size)
    broken = size.broken_takes(SampleConfig().seed)
    assert broken == {"1_ada_0_3_3": "truncated_npz", "1_ada_0_61_61": "truncated_wav",
                      "2_bram_0_3_3": "missing_textgrid"}
    meta = json.loads((tmp_path / "beat2g1_sample.json").read_text())
    assert {t["id"]: t["broken"] for t in meta["takes"] if "broken" in t} == {
        take: dict(zip(("file", "what", "expected_error"), BROKEN_KINDS[kind], strict=True))
        for take, kind in broken.items()}
    with open(grown / "train_test_split.csv", newline="") as handle:
        splits = {row["id"]: row["type"] for row in csv.DictReader(handle)}
    assert list(splits) == [t["id"] for t in meta["takes"]] and len(splits) == 2 * 5 + 3
    assert {splits[take] for take in broken} == {"train"}
    corpus = discover(grown)
    assert [type(p) for p in corpus.problems] == [MissingPartnerError]
    assert "textgrid/2_bram_0_3_3.TextGrid" in str(corpus.problems[0])
    assert not (grown / "textgrid" / "2_bram_0_3_3.TextGrid").exists()
    with pytest.raises(AudioFileError, match="truncated"):
        load_take(next(f for f in corpus.takes if str(f.take_id) == "1_ada_0_61_61"))
    default = [p.relative_to(root) for p in root.rglob("*") if p.parent != root and p.name[:2] in ("1_", "2_")]
    assert len(default) == 3 * (4 + 3)  # ada's takes 1, 2, 65 and 3, bram's 1, 2 and 73
    assert all((grown / p).read_bytes() == (root / p).read_bytes() for p in default)
    written = {p.relative_to(grown) for p in grown.rglob("*") if p.is_file() and p.parent != grown}
    assert len(written) == 3 * (2 * 5 + 3) - 1  # every take's three files, the missing TextGrid's take two
