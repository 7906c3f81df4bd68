"""The embedded sample corpus: a small, deterministic BEAT2-format tree generated in seconds.

Layout (exactly BEAT2's): ``beat_english_v2.0.0/{smplxflame_30/*.npz, wave16k/*.wav, textgrid/*.TextGrid,
train_test_split.csv, readme.md}``, plus ``beat2g1_sample.json`` listing every take, the generator
settings, and what each deliberately bad take or file is expected to trigger.

It is synthetic data for offline runs and tests: six invented speakers, three takes each, speech-like
audio, MFA-style alignments, and SMPL-X poses for the stand-in body model (``standin_body_model.npz``,
written beside the tree).  It is not BEAT2 and not SMPL-X.  A :class:`CorpusSize` scales it (``beat2g1 sample
--speakers N --takes-per-speaker M``, for measuring how a build grows): every take is generated from its own seed
``[seed, speaker id, take number]``, so a larger corpus contains the smaller one's takes byte for byte, and the
default size writes exactly the default corpus.

Broken files: the default corpus has three broken takes (:data:`BROKEN_FILES`: a truncated npz, an MP3 named
``.wav``, a malformed TextGrid).  A larger corpus adds more at a stated rate, one for every :data:`BROKEN_EVERY`
clean takes beyond the default corpus's, cycling through every kind of :data:`BROKEN_KINDS` (also a missing
TextGrid, NaN frames in the poses, a truncated WAV), so a rehearsal at scale meets each kind many times.  The rate
is an assumption: no share of broken files in BEAT2 has been measured (one MP3 named ``.wav`` is known, in the
PantoMatrix repository).  Each is recorded in ``beat2g1_sample.json`` (``broken``: the file, what is wrong, the
typed error the reader must raise) and listed in the split CSV like any take of its number.

Motion (version 2) behaves like real BEAT2 motion measured through the stand-in (shared notes,
contacts.md §1): near-straight knees, real steps with the other foot planted, about a metre
of pelvis travel, one crouch-like dip of about 10 cm, 1-3 mm of smoothed mocap jitter, one glitch frame,
and two clean takes whose floor is not at y = 0 (:data:`FLOOR_OFFSETS`).  A take's motion is the upper
body of :mod:`beat2g1.sample.gestures`, the pelvis and legs of :mod:`beat2g1.sample.stance` (two-bone IK on
the subject's rest skeleton) and the artefacts of :mod:`beat2g1.sample.mocap`; ``beat2g1_sample.json``
records each take's traits and, under ``trait_expectations``, what they must and must not trigger.

Version 3 adds two defect takes whose motion is kinematically clean but physically infeasible for the G1: a
sustained forward lean that keeps the centre of mass ahead of the toes (:class:`beat2g1.sample.stance.Lean`;
:data:`PHYSICAL_DEFECTS`: dropped by the balance filter alone) and hand flaps too fast for the wrist motors
(:data:`beat2g1.sample.gestures.FLAP_HZ`), which retargeting v3 slows to the motor table's speeds (kept).

Version 4 adds three traits of the real BEAT2 take (``tests/data/real/beat2``) that the synthetic motion lacked:
hovering feet (every second step a 5-10 cm shuffle with the ankle 1.2-2 cm up, inside the contact band), hands
resting beside the thighs between gestures (about half the takes), and steps on both feet (2-3 per moving take,
alternating); :data:`TRAIT_EXPECTATIONS` says what each must and must not trigger.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.beat2 import Audio, Beat2Motion, save_audio, save_motion, save_textgrid
from beat2g1.beat2.ids import MAX_SPEECH_TAKE
from beat2g1.errors import ConfigurationError
from beat2g1.sample.gestures import FPS, J, MotionStyle, gesture_motion
from beat2g1.sample.mocap import Glitch, MocapNoise, add_glitch, add_jitter, glitch_frame
from beat2g1.sample.script import Script, write_script
from beat2g1.sample.speech import SAMPLE_RATE, Voice, synthesize
from beat2g1.sample.stance import STANCE_JOINTS, LegGeometry, plan_stance, sliding_offset, stance_motion
from beat2g1.smplx import BodyModel, StandinConfig, joint_fk, load_body_model, rest_joints, write_standin_body_model

SAMPLE_VERSION = 5
LANGUAGE_DIR = "beat_english_v2.0.0"
BODY_MODEL_FILE = "standin_body_model.npz"

# (speaker id, name, female, f0 Hz, takes) -- invented speakers, BEAT2 naming scheme.
SPEAKERS = (
    (1, "ada", True, 205.0, (1, 2, 65)),
    (2, "bram", False, 112.0, (1, 2, 73)),
    (3, "cleo", True, 190.0, (1, 2, 73)),
    (4, "dario", False, 124.0, (1, 2, 81)),
    (5, "eun", True, 218.0, (1, 2, 95)),
    (6, "farid", False, 104.0, (1, 2, 87)),
)
#: Invented names of the speakers after :data:`SPEAKERS` (ids 7..30; BEAT2 English has 30 speaker ids).
EXTRA_NAMES = ("gwen", "hugo", "ines", "jonas", "kira", "lars", "mina", "nils", "oona", "pavel", "quinn", "rosa",
               "sami", "tomas", "uma", "viktor", "wren", "xiao", "yara", "zeno", "alba", "bodo", "cyra", "dov")
#: The val take of an extra speaker, by ``speaker id % 7``: one take of each emotion but neutral's.
_EXTRA_VAL_TAKES = (65, 73, 81, 87, 95, 103, 111)
#: Takes whose motion is deliberately bad: (kind, the quality filter that must drop its clips, or None where the
#: default retargeter must make the motion feasible, why).  The defects of takes 1 replace clean test-split takes
#: (the train and val splits keep their takes).
MOTION_DEFECTS = {
    "3_cleo_0_73_73": ("arms_through_torso", "self_collision", "the forearms fold into the chest"),
    "4_dario_0_2_2": ("beyond_reach", "smoothness",
                      "a tall subject throws the arms straight up, beyond the robot's reach: the arms would jump; the "
                      "retargeter's joint speed limits make it a swing at full speed, whose body jerk (2,300-2,600 "
                      "m/s^3, measured) the smoothness filter drops"),
    "5_eun_0_2_2": ("jitter", "smoothness",
                    "a 9-13 Hz tremor of both arms; the retargeter passes on less of it than the subject has (speed "
                    "limits, the whole-clip refinement, the hands kept off the hips): measured, 0.22-0.31 of the "
                    "robot's joint-velocity energy above 6 Hz against the high_frequency threshold of 0.25 (1 of 5 "
                    "clips), a mean body jerk of 290-370 m/s^3 against the smoothness threshold of 150 (all)"),
    "6_farid_0_87_87": ("feet_sliding", "foot_contact", "the body glides while the legs stay still"),
    "2_bram_0_2_2": ("length_mismatch", "duration", "the motion stops 6 s before the speech does"),
    "2_bram_0_1_1": ("sustained_lean", "balance",
                     "the speaker leans forward from the ankles for the whole take, feet planted, joints smooth: "
                     "the centre of mass stays ahead of the toes"),
    "5_eun_0_1_1": ("one_leg_stance", "balance",
                    "the speaker holds one foot 15-20 cm up for the whole take, as if on a step the capture does not "
                    "see, the pelvis between both feet: on its one planted foot the robot's centre of mass would "
                    "have to move half a stance width beside it, beyond what its legs carry"),
    "6_farid_0_1_1": ("fast_wrists", None,
                      "every stroke ends in a 0.4 s hand flap at 3.5 Hz, 1.3 rad (28.6 rad/s): too fast for the "
                      "wrist motors, yet smooth, in range and below 6 Hz; the default retargeter holds every joint to "
                      "the motor table's speed, so the robot's flaps are ones the wrists can do (torque peak 0.40-0.59 "
                      "of the limits, measured) and its clips are kept (the gmr preset, without speed limits, passes "
                      "the flaps on to the torque filter)"),
}
#: Defects of motion that is kinematically clean: their clips are dropped by their expected filter *alone*.
PHYSICAL_DEFECTS = frozenset({"sustained_lean", "one_leg_stance"})
#: Clean takes recorded with the floor away from y = 0 (m, Y-up, the whole take shifted), like PHUMA's floor
#: at y = 1.35 - pelvis height: per-clip grounding must remove it.
FLOOR_OFFSETS = {"3_cleo_0_1_1": 0.30, "6_farid_0_2_2": -0.20}
#: What the realistic traits (versions 2 and 4) must and must not trigger downstream (written to beat2g1_sample.json).
TRAIT_EXPECTATIONS = {
    "knees": {"what": "near-straight knees, flexion 4-25 degrees (standing 5-12, more in the dip and swings)",
              "must": "be retargeted without chattering on the G1 knee's hyperextension stop",
              "must_not": "trigger high_frequency, smoothness or joint_continuity"},
    "steps": {"what": "2-3 real steps per take on alternating feet (both feet step): the ankle lifts 4-12 cm and "
                      "lands 10-28 cm away, turned up to 0.2 rad, the other foot planted; the pelvis moves over "
                      "the new support",
              "must": "keep the stance foot fixed (no sliding) and be seen as a swing, not a contact",
              "must_not": "trigger foot_contact (sliding, floating or penetration) or set the ground"},
    "hover_steps": {"what": "every second step a hover (version 4, seen on the real BEAT2 take): the foot shuffles "
                            "5-10 cm with the ankle lifted only 1.2-2 cm, inside the 2 cm contact band",
                    "must": "be retargeted with the robot's foot either held or lifted clear of the contact band "
                            "before it travels (no horizontal motion within the band)",
                    "must_not": "trigger foot_contact (low feet slide) or drag the planted foot"},
    "hands_by_thighs": {"what": "about half the takes rest the hands beside the thighs between gestures "
                                "(version 4, as the real speaker does), the arms hanging straight down",
                        "must": "keep the retargeter's hand-body clearance margin on the self-collision filter's "
                                "hulls (wrist to hip and thigh links)",
                        "must_not": "trigger self_collision"},
    "pelvis_travel": {"what": "about 1 m of horizontal pelvis path per take (steps, weight shifts, sway)",
                      "must_not": "trigger joint_continuity (root jumps) or make the feet slide"},
    "dip": {"what": "one crouch-like dip of the pelvis of 8-12 cm per take, knees bent, feet planted",
            "must_not": "set the ground (a floor from the lowest frame would float every standing frame) or "
                        "trigger foot_contact"},
    "noise": {"what": "1-3 mm of smoothed (Gaussian, 2 frames) jitter on every body joint's position",
              "must_not": "trigger high_frequency (its velocity energy share above 6 Hz stays well below 0.25) "
                          "or make a planted foot count as sliding"},
    "glitch": {"what": "one frame per take on which the whole body drops 2-3 cm",
               "must_not": "set the ground (a single minimum latches onto it), or drop its clip"},
    "floor_offset": {"what": "two clean takes whose floor is at y = +0.30 m and -0.20 m (FLOOR_OFFSETS)",
                     "must": "be removed by per-clip grounding (soles on z = 0 after retargeting)",
                     "must_not": "trigger foot_contact (floating or penetration)"},
    "all": {"must_not": "make any clip of a clean take be dropped by a quality filter"},
}
#: How each take's ``motion`` record in beat2g1_sample.json reads.
MOTION_RECORD = (
    "Times in s from the take's start, lengths in m, angles in rad, positions in BEAT2's Y-up world as (x, z) "
    "ankle ground positions (Z-up after FK: (x, -z)), floor at y = 0 before floor_offset_m. steps: foot, lift "
    "and land times, peak ankle lift (height), start/end ground positions, foot headings, peak toe-up pitch, "
    "length_m. dip: deepest from time to time + hold, depth, down/up durations, forward pelvis pitch. lean (the "
    "sustained_lean take only): start and rise time of the minimum-jerk ramp and the forward pelvis offset. "
    "raised_foot (the one_leg_stance take only): the foot, start and rise time of its minimum-jerk ramp and the "
    "ankle's height above its planted spot. glitch: "
    "frame index and depth_m of the one-frame drop of the whole body. noise: MocapNoise settings and the "
    "measured joint-position jitter RMS over body joints 0-21 (joint_rms_m). pelvis_path_clean_m: horizontal "
    "pelvis path without jitter. knee_flexion_standing_deg: planned flexion of the straighter standing knee.")
#: The kinds of broken take: (the file that is broken, what is wrong with it, the typed error the reader must raise:
#: that class or a subclass; a take without its TextGrid is reported by discovery, which pairs a take's files by
#: stem).  A larger corpus's extra broken takes take them in this order, the kinds the default corpus lacks first.
BROKEN_KINDS = {
    "missing_textgrid": ("textgrid", "no TextGrid (the file is not written)", "MissingPartnerError"),
    "nan_poses": ("motion", "NaN frames in poses (half a second mid-take)", "NonFiniteFramesError"),
    "truncated_wav": ("audio", "truncated WAV (its second half cut off)", "AudioFileError"),
    "truncated_npz": ("motion", "truncated npz", "MotionFileError"),
    "mp3_wav": ("audio", "an MP3 stream named .wav", "AudioFileError"),
    "malformed_textgrid": ("textgrid", "malformed TextGrid", "TextGridError"),
}
#: The default corpus's broken takes, by kind: take 3 of speakers 1, 3 and 5, in every corpus that holds the speaker.
BROKEN_FILES = {"1_ada_0_3_3": "truncated_npz", "3_cleo_0_3_3": "mp3_wav", "5_eun_0_3_3": "malformed_textgrid"}
#: The rate of broken takes beyond the default corpus: one for every this many clean takes (of each speaker, at
#: positions ``p`` with ``(speaker id + p) % BROKEN_EVERY == 0``).  An assumption (module docstring): a third, so that
#: ``--hours 0.3`` (6 x 4 takes) already holds the two kinds the default corpus lacks and ``--hours 0.4`` (6 x 6)
#: every kind; the largest corpus (30 x 60, 22 h) holds 594 more broken takes, a speaker at most 20.
BROKEN_EVERY = 3
#: Most clean takes per speaker (BEAT2's neutral speech takes are 1-64; take 3 of every speaker is left out).
MOST_TAKES = 60


@dataclass(frozen=True)
class SampleConfig:
    """Generator settings (version 5: the one_leg_stance defect).  ``mocap_artefacts = False`` writes the same
    takes without the jitter and the glitch frame (for measuring them); everything else is identical."""

    version: int = SAMPLE_VERSION
    seed: int = 20261212
    min_take_seconds: float = 30.0
    max_take_seconds: float = 60.0
    mocap_artefacts: bool = True
    noise_rms_m: tuple[float, float] = (0.0015, 0.0025)  # range of the per-take joint-position jitter (RMS)


@dataclass(frozen=True)
class CorpusSize:
    """How many speakers and clean takes per speaker the corpus holds.

    The first six speakers are :data:`SPEAKERS` (with their defects and broken files: those takes stay what they
    are), the rest invented (:data:`EXTRA_NAMES`, ids 7..30, odd ids female, pitch drawn from
    ``[seed, speaker id]``).  A speaker's takes are its first ``takes_per_speaker`` of: take 1 (the test split),
    take 2, its val take (the third of :data:`SPEAKERS`' numbers; for an extra speaker one per emotion,
    :data:`_EXTRA_VAL_TAKES`), then takes 4, 5, ... (neutral, train).

    Broken takes come after a speaker's clean ones: its take 3 of :data:`BROKEN_FILES`, then one for each of its
    clean takes beyond the default corpus's (positions past 3, or any of a speaker past the sixth) at a position
    ``p`` with ``(speaker id + p) % BROKEN_EVERY == 0``.  Their kinds come in turn (:data:`BROKEN_KINDS`' order) in
    the order :meth:`for_hours` adds their clean takes, and their numbers are ones no clean take has at any size
    (3, then 61, 62, ..., the emotion takes but the speaker's val take), so a size's broken takes are the same
    files in every larger size and the default size has exactly :data:`BROKEN_FILES`.
    """

    speakers: int = len(SPEAKERS)
    takes_per_speaker: int = 3

    def __post_init__(self) -> None:
        most = len(SPEAKERS) + len(EXTRA_NAMES)
        if not 1 <= self.speakers <= most:
            raise ConfigurationError(f"--speakers: expected 1..{most} (BEAT2 English speaker ids), got {self.speakers}")
        if not 1 <= self.takes_per_speaker <= MOST_TAKES:
            raise ConfigurationError(f"--takes-per-speaker: expected 1..{MOST_TAKES} (neutral speech takes), got "
                                     f"{self.takes_per_speaker}")

    @classmethod
    def for_hours(cls, hours: float, config: SampleConfig = SampleConfig()) -> CorpusSize:
        """The smallest size on a fixed path of growing sizes whose takes last at least ``hours`` (their drawn
        lengths, :class:`SampleConfig`'s 30-60 s; the motion is a few frames shorter): the six speakers of
        :data:`SPEAKERS` with 1 to 10 takes each, then 10 takes each of up to 30 speakers, then up to 60 takes each.
        Both counts only grow along the path, so a corpus for more hours holds one for fewer byte for byte."""
        most = (len(SPEAKERS) + len(EXTRA_NAMES)) * MOST_TAKES * config.min_take_seconds / 3600
        if not 0 < hours <= most:
            raise ConfigurationError(f"--hours: expected more than 0 and at most {most:g} (30 speakers x "
                                     f"{MOST_TAKES} takes), got {hours:g}")
        for speakers, takes in _growth_path():
            size = cls(speakers, takes)
            if size.seconds(config) >= 3600 * hours:
                return size
        return size

    def seconds(self, config: SampleConfig = SampleConfig()) -> float:
        """The drawn length (s) of every take of this size, summed (the broken ones left out)."""
        return sum(float(_take_rng(config, row[0], take).uniform(config.min_take_seconds, config.max_take_seconds))
                   for row in self.speaker_rows(config.seed) for take in row[4])

    def speaker_rows(self, seed: int) -> list[tuple]:
        """``(speaker id, name, female, f0 Hz, take numbers, val take number)`` of every speaker, in order."""
        rows = list(SPEAKERS[:self.speakers])
        for speaker_id in range(len(SPEAKERS) + 1, self.speakers + 1):
            female = speaker_id % 2 == 1  # as in SPEAKERS
            pitch = (180.0, 225.0) if female else (100.0, 130.0)
            f0 = float(np.random.default_rng([seed, speaker_id]).uniform(*pitch))
            rows.append((speaker_id, EXTRA_NAMES[speaker_id - len(SPEAKERS) - 1], female, f0,
                         (1, 2, _EXTRA_VAL_TAKES[speaker_id % 7])))
        extra = tuple(range(4, 4 + max(self.takes_per_speaker - 3, 0)))
        return [(*row[:4], (*row[4], *extra)[:self.takes_per_speaker], row[4][2]) for row in rows]

    def broken_takes(self, seed: int) -> dict[str, str]:
        """Take id -> kind (:data:`BROKEN_KINDS`) of every broken take of this size, in the order they are written."""
        return {f"{row[0]}_{row[1]}_0_{take}_{take}": kind for row in self.speaker_rows(seed)
                for take, kind in _broken_takes(row[0], row[1], len(row[4]), row[5])}


def _growth_path() -> list[tuple[int, int]]:
    """The sizes ``(speakers, takes per speaker)`` :meth:`CorpusSize.for_hours` walks, in order: the six speakers
    of :data:`SPEAKERS` with 1 to 10 takes each, then 10 takes each of up to 30 speakers, then up to 60 takes each."""
    most = len(SPEAKERS) + len(EXTRA_NAMES)
    return ([(len(SPEAKERS), m) for m in range(1, 11)] + [(n, 10) for n in range(len(SPEAKERS) + 1, most + 1)]
            + [(most, m) for m in range(11, MOST_TAKES + 1)])


@cache
def _extra_broken() -> dict[tuple[int, int], str]:
    """``(speaker id, position of a clean take) -> kind`` of the broken take each such clean take beyond the default
    corpus's brings (:class:`CorpusSize`), the kinds in turn in the order :func:`_growth_path` adds the clean takes
    (within a step, by speaker id and position)."""
    default, kinds = CorpusSize(), list(BROKEN_KINDS)
    seen: set[tuple[int, int]] = set()
    slots: list[tuple[int, int]] = []
    for speakers, takes in _growth_path():
        new = sorted({(s, p) for s in range(1, speakers + 1) for p in range(1, takes + 1)} - seen)
        seen.update(new)
        slots += [(s, p) for s, p in new if (s + p) % BROKEN_EVERY == 0
                  and (s > default.speakers or p > default.takes_per_speaker)]
    return {slot: kinds[k % len(kinds)] for k, slot in enumerate(slots)}


def _broken_takes(speaker_id: int, name: str, takes: int, val_take: int) -> list[tuple[int, str]]:
    """``(take number, kind)`` of the broken takes of a speaker with ``takes`` clean takes, in the order they are
    written (:class:`CorpusSize`): a take of :data:`BROKEN_FILES`, then those of :func:`_extra_broken`."""
    fixed = BROKEN_FILES.get(f"{speaker_id}_{name}_0_3_3")
    extra = [_extra_broken()[speaker_id, p] for p in range(1, takes + 1) if (speaker_id, p) in _extra_broken()]
    free = [n for n in (3, *range(MOST_TAKES + 1, MAX_SPEECH_TAKE + 1)) if n != val_take and not (n == 3 and fixed)]
    return ([(3, fixed)] if fixed else []) + [(free[k], kind) for k, kind in enumerate(extra)]


def _take_rng(config: SampleConfig, speaker: int, take: int) -> np.random.Generator:
    return np.random.default_rng([config.seed, speaker, take])


#: Joint-position jitter RMS (m, body joints 0-21) per radian of ``MocapNoise.angle_rad`` on the stand-in, with
#: ``trans_m = 0.3 x`` the target RMS (measured: the recorded ``joint_rms_m`` lands within 1.6-2.6 mm for
#: targets of 1.5-2.5 mm).
_RMS_PER_RAD = 1.1


def _floor_y(model: BodyModel, betas: np.ndarray) -> float:
    """Model-frame y of the rest mesh's lowest vertex (the soles) for these betas."""
    vertices = model.v_template + model.shapedirs[:, :, :betas.size] @ betas.astype(np.float64)
    return float(vertices[:, 1].min())


def _take_motion(poses: np.ndarray, betas: np.ndarray, take_id: str, duration: float, style: MotionStyle,
                 model: BodyModel, script: Script, config: SampleConfig, seeds: list[int]):
    """Poses (T, 165) and trans (T, 3) of a take: upper body + stance + artefacts; and the trait record."""
    frames = poses.shape[0]
    rest = rest_joints(model, betas)
    legs = LegGeometry.from_rest(rest, _floor_y(model, betas))
    stance_rng, noise_rng = (np.random.default_rng([*seeds, k]) for k in (1, 2))
    plan = plan_stance(stance_rng, duration, style.facing, legs, moving=style.defect != "feet_sliding",
                       lean=style.defect == "sustained_lean", raised=style.defect == "one_leg_stance")
    lower = stance_motion(plan, legs, frames, FPS)
    rotvec = poses.reshape(frames, 55, 3).astype(np.float64)
    rotvec[:, list(STANCE_JOINTS)] = lower.rotvecs
    rotvec[:, J["spine1"]] = (Rotation.from_rotvec(lower.spine_correction)
                              * Rotation.from_rotvec(rotvec[:, J["spine1"]])).as_rotvec()
    poses, trans = rotvec.reshape(frames, 165), lower.trans
    if style.defect == "feet_sliding":  # the body glides about while the legs stay still
        trans = trans + sliding_offset(frames, FPS)
    target = float(noise_rng.uniform(*config.noise_rms_m))
    noise = MocapNoise(angle_rad=target / _RMS_PER_RAD, trans_m=0.3 * target)
    glitch = Glitch(frame=glitch_frame(script, frames, noise_rng, FPS), depth_m=float(noise_rng.uniform(0.02, 0.03)))
    record = {"steps": [{**asdict(s), "length_m": s.length} for s in plan.steps],
              "dip": asdict(plan.dip) if plan.dip else None,
              **({"lean": asdict(plan.lean)} if plan.lean else {}),
              **({"raised_foot": asdict(plan.raised)} if plan.raised else {}),
              "knee_flexion_standing_deg": float(np.degrees(plan.knee_flexion)),
              "pelvis_path_clean_m": float(np.linalg.norm(np.diff(lower.trans[:, [0, 2]], axis=0), axis=1).sum())}
    if config.mocap_artefacts:
        clean = joint_fk(rest, poses, trans, z_up=False).positions[:, :22]
        poses, trans = add_jitter(poses, trans, noise, noise_rng)
        jitter = joint_fk(rest, poses, trans, z_up=False).positions[:, :22] - clean
        record["noise"] = {**asdict(noise), "joint_rms_m": float(np.sqrt((jitter ** 2).sum(-1).mean()))}
        trans = add_glitch(trans, glitch)
        record["glitch"] = asdict(glitch)
    offset = FLOOR_OFFSETS.get(take_id, 0.0)
    trans = trans + (0.0, offset, 0.0)
    record["floor_offset_m"] = offset
    return poses, trans, record


def _write_take(root: Path, take_id: str, speaker: tuple, take: int, config: SampleConfig, body: StandinConfig,
                model: BodyModel, defect: str | None) -> dict:
    speaker_id, _, female, f0, _ = speaker
    rng = _take_rng(config, speaker_id, take)
    duration = float(rng.uniform(config.min_take_seconds, config.max_take_seconds))
    script = write_script(rng, duration, syllable_time=float(rng.uniform(0.17, 0.23)))
    samples = synthesize(script, Voice(f0=f0, formant_scale=1.15 if female else 1.0), rng)
    # Motion is a few frames shorter than the audio, as in BEAT2 (e.g. 63.53 s of motion, 64.10 s of audio).
    frames = int(script.duration * FPS) - int(rng.integers(0, 12))
    if defect == "length_mismatch":
        frames -= 6 * FPS
    style = MotionStyle(gesture_rate=float(rng.uniform(0.45, 0.8)), amplitude=float(rng.uniform(0.8, 1.2)),
                        right_handed=0.75 if speaker_id % 2 else 0.35, facing=float(rng.uniform(-0.5, 0.5)),
                        hands_by_thighs=bool(rng.random() < 0.5), defect=defect)
    poses, voiced = gesture_motion(script, frames, style, rng)
    betas = np.zeros(body.num_betas, np.float32)
    betas[:4] = rng.normal(0.0, 0.6, 4)
    if defect == "beyond_reach":
        betas[0] = 3.0  # a subject about 15 % taller
    poses, trans, traits = _take_motion(poses, betas, take_id, frames / FPS, style, model, script, config,
                                        [config.seed, speaker_id, take])
    expressions = np.zeros((frames, body.num_expressions))
    expressions[:, 0] = 0.8 * voiced
    expressions[:, 1] = 0.2 * np.sin(2 * np.pi * 0.1 * np.arange(frames) / FPS)
    motion = Beat2Motion(poses=poses.astype(np.float32), trans=trans, betas=betas,
                         expressions=expressions, mocap_frame_rate=FPS, model="smplx2020", gender="neutral")
    save_motion(root / "smplxflame_30" / f"{take_id}.npz", motion)
    # BEAT2 stores some takes as IEEE float32 WAV and others as PCM16.
    save_audio(root / "wave16k" / f"{take_id}.wav", Audio(samples, SAMPLE_RATE),
               subtype="FLOAT" if take % 2 else "PCM_16")
    words, phones = script.alignment()
    save_textgrid(root / "textgrid" / f"{take_id}.TextGrid", words, script.duration, phones)
    return {"id": take_id, "frames": frames, "audio_seconds": script.duration, "words": len(words),
            "style": asdict(style), "motion": traits}


def break_files(root: Path, take_id: str, kind: str) -> None:
    """Break the take ``take_id`` written under the language folder ``root`` as :data:`BROKEN_KINDS` ``[kind]`` says
    (also for tests that break a copy of a clean take)."""
    paths = {"motion": root / "smplxflame_30" / f"{take_id}.npz", "audio": root / "wave16k" / f"{take_id}.wav",
             "textgrid": root / "textgrid" / f"{take_id}.TextGrid"}
    path = paths[BROKEN_KINDS[kind][0]]
    if kind == "missing_textgrid":
        path.unlink()
    elif kind in ("truncated_npz", "truncated_wav"):
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "nan_poses":  # the markers lost for half a second; save_motion refuses NaN, so np.savez as it does
        with np.load(path) as archive:
            arrays = {key: archive[key] for key in archive.files}
        middle = arrays["poses"].shape[0] // 2
        arrays["poses"][middle:middle + FPS // 2] = np.nan
        with open(path, "wb") as handle:
            np.savez(handle, **arrays)
    elif kind == "mp3_wav":
        path.write_bytes(b"ID3\x04\x00\x00\x00\x00\x00\x00" + b"\xff\xfb\x90\x64" * 4000)
    else:
        text = path.read_text()
        path.write_text(text[: len(text) // 3].replace("xmax", "xm@x"))


def write_sample_corpus(out: str | os.PathLike[str], config: SampleConfig = SampleConfig(),
                        body_model: str | os.PathLike[str] | None = None, size: CorpusSize = CorpusSize()) -> Path:
    """Generate the corpus of ``size`` under ``out`` (and the stand-in body model); returns the language folder.
    A size other than the default is recorded in ``beat2g1_sample.json`` (``size``); so is every broken take
    (``broken``, :class:`CorpusSize`), listed in the split CSV as BEAT2 lists a take of its number."""
    out = Path(out)
    root = out / LANGUAGE_DIR
    for folder in ("smplxflame_30", "wave16k", "textgrid"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    body = StandinConfig()
    model_path = Path(body_model) if body_model else out / BODY_MODEL_FILE
    write_standin_body_model(model_path, body)
    model = load_body_model(model_path)
    takes, split_rows = [], []
    for *speaker, val_take in size.speaker_rows(config.seed):
        speaker_id, name, _, _, numbers = speaker
        broken = dict(_broken_takes(speaker_id, name, len(numbers), val_take))
        for take in (*numbers, *broken):
            take_id = f"{speaker_id}_{name}_0_{take}_{take}"
            defect = MOTION_DEFECTS.get(take_id, (None,))[0]
            record = _write_take(root, take_id, speaker, take, config, body, model, defect)
            if take in broken:
                break_files(root, take_id, broken[take])
                part, what, error = BROKEN_KINDS[broken[take]]
                record["broken"] = {"file": part, "what": what, "expected_error": error}
            if defect:
                _, expected, why = MOTION_DEFECTS[take_id]
                record["defect"] = {"kind": defect, "expected_filter": expected, "what": why,
                                    "only_that_filter": defect in PHYSICAL_DEFECTS}
            takes.append(record)
            split_rows.append((take_id, "test" if take == 1 else "val" if take == val_take else "train"))
    with open(root / "train_test_split.csv", "w", newline="") as handle:
        handle.write("id,type\n" + "".join(f"{i},{s}\n" for i, s in split_rows))
    (root / "readme.md").write_text(
        "# beat2g1 sample corpus (synthetic)\n\nGenerated by `beat2g1 sample`: invented speakers, synthetic\n"
        "speech-like audio and SMPL-X poses for the beat2g1 stand-in body model. Same layout and file formats as\n"
        "BEAT2 (beat_english_v2.0.0); not BEAT2 data. See ../beat2g1_sample.json for what each take contains.\n")
    meta = {"sample_version": SAMPLE_VERSION, "config": asdict(config), "body_model": os.path.relpath(model_path, out),
            "body_model_config": asdict(body), "trait_expectations": TRAIT_EXPECTATIONS,
            "motion_record": MOTION_RECORD, "takes": takes}
    if size != CorpusSize():
        meta["size"] = asdict(size)
    (out / "beat2g1_sample.json").write_text(json.dumps(meta, indent=1) + "\n")
    return root
