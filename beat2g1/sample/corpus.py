"""The embedded sample corpus: a small, deterministic BEAT2-format tree generated in seconds.

Layout (exactly BEAT2's): ``beat_english_v2.0.0/{smplxflame_30/*.npz, wave16k/*.wav, textgrid/*.TextGrid,
train_test_split.csv, readme.md}``, plus ``beat2g1_sample.json`` listing every take, the generator
settings, and what each deliberately bad take or file is expected to trigger.

It is synthetic data for offline runs and tests: six invented speakers, three takes each, speech-like
audio, MFA-style alignments, and SMPL-X poses for the stand-in body model (``standin_body_model.npz``,
written beside the tree).  It is not BEAT2 and not SMPL-X.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from beat2g1.beat2 import Audio, Beat2Motion, save_audio, save_motion, save_textgrid
from beat2g1.sample.gestures import FPS, MotionStyle, gesture_motion
from beat2g1.sample.script import write_script
from beat2g1.sample.speech import SAMPLE_RATE, Voice, synthesize
from beat2g1.smplx import StandinConfig, standing_trans, write_standin_body_model

SAMPLE_VERSION = 1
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
#: Takes whose motion is deliberately bad: (kind, the quality filter that must drop its clips, why).
MOTION_DEFECTS = {
    "3_cleo_0_73_73": ("arms_through_torso", "self_collision", "the forearms fold into the chest"),
    "4_dario_0_2_2": ("beyond_reach", "joint_continuity",
                      "a tall subject throws the arms straight up, beyond the robot's reach: the arms jump"),
    "5_eun_0_2_2": ("jitter", "high_frequency", "a 9-13 Hz tremor of both arms"),
    "6_farid_0_87_87": ("feet_sliding", "foot_contact", "the body glides while the legs stay still"),
    "2_bram_0_2_2": ("length_mismatch", "duration", "the motion stops 6 s before the speech does"),
}
#: Extra takes whose files are broken, and the typed error the reader must raise.
BROKEN_FILES = {
    "1_ada_0_3_3": ("motion", "truncated npz", "MotionFileError"),
    "3_cleo_0_3_3": ("audio", "an MP3 stream named .wav", "AudioFileError"),
    "5_eun_0_3_3": ("textgrid", "malformed TextGrid", "TextGridError"),
}


@dataclass(frozen=True)
class SampleConfig:
    """Generator settings (version 1)."""

    version: int = SAMPLE_VERSION
    seed: int = 20261212
    min_take_seconds: float = 30.0
    max_take_seconds: float = 60.0


def _take_rng(config: SampleConfig, speaker: int, take: int) -> np.random.Generator:
    return np.random.default_rng([config.seed, speaker, take])


def _write_take(root: Path, take_id: str, speaker: tuple, take: int, config: SampleConfig, body: StandinConfig,
                defect: str | None) -> dict:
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
                        defect=defect)
    poses, offset, voiced = gesture_motion(script, frames, style, rng)
    betas = np.zeros(body.num_betas, np.float32)
    betas[:4] = rng.normal(0.0, 0.6, 4)
    if defect == "beyond_reach":
        betas[0] = 3.0  # a subject about 15 % taller
    expressions = np.zeros((frames, body.num_expressions))
    expressions[:, 0] = 0.8 * voiced
    expressions[:, 1] = 0.2 * np.sin(2 * np.pi * 0.1 * np.arange(frames) / FPS)
    motion = Beat2Motion(poses=poses.astype(np.float32), trans=standing_trans(body) + offset, betas=betas,
                         expressions=expressions, mocap_frame_rate=FPS, model="smplx2020", gender="neutral")
    save_motion(root / "smplxflame_30" / f"{take_id}.npz", motion)
    # BEAT2 stores some takes as IEEE float32 WAV and others as PCM16.
    save_audio(root / "wave16k" / f"{take_id}.wav", Audio(samples, SAMPLE_RATE),
               subtype="FLOAT" if take % 2 else "PCM_16")
    words, phones = script.alignment()
    save_textgrid(root / "textgrid" / f"{take_id}.TextGrid", words, script.duration, phones)
    return {"id": take_id, "frames": frames, "audio_seconds": script.duration, "words": len(words),
            "style": asdict(style)}


def _break_files(root: Path, take_id: str, part: str) -> None:
    paths = {"motion": root / "smplxflame_30" / f"{take_id}.npz", "audio": root / "wave16k" / f"{take_id}.wav",
             "textgrid": root / "textgrid" / f"{take_id}.TextGrid"}
    path = paths[part]
    if part == "motion":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif part == "audio":
        path.write_bytes(b"ID3\x04\x00\x00\x00\x00\x00\x00" + b"\xff\xfb\x90\x64" * 4000)
    else:
        text = path.read_text()
        path.write_text(text[: len(text) // 3].replace("xmax", "xm@x"))


def write_sample_corpus(out: str | os.PathLike[str], config: SampleConfig = SampleConfig(),
                        body_model: str | os.PathLike[str] | None = None) -> Path:
    """Generate the corpus under ``out`` (and the stand-in body model); returns the language folder."""
    out = Path(out)
    root = out / LANGUAGE_DIR
    for folder in ("smplxflame_30", "wave16k", "textgrid"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    body = StandinConfig()
    takes, split_rows = [], []
    for speaker in SPEAKERS:
        speaker_id, name, _, _, numbers = speaker
        for take in (*numbers, 3):
            take_id = f"{speaker_id}_{name}_0_{take}_{take}"
            broken = BROKEN_FILES.get(take_id)
            if take == 3 and broken is None:
                continue
            defect = MOTION_DEFECTS.get(take_id, (None,))[0]
            record = _write_take(root, take_id, speaker, take, config, body, defect)
            if broken:
                _break_files(root, take_id, broken[0])
                record["broken"] = {"file": broken[0], "what": broken[1], "expected_error": broken[2]}
            if defect:
                _, expected, why = MOTION_DEFECTS[take_id]
                record["defect"] = {"kind": defect, "expected_filter": expected, "what": why}
            takes.append(record)
            split_rows.append((take_id, "test" if take == 1 else "val" if take == numbers[2] else "train"))
    with open(root / "train_test_split.csv", "w", newline="") as handle:
        handle.write("id,type\n" + "".join(f"{i},{s}\n" for i, s in split_rows))
    (root / "readme.md").write_text(
        "# beat2g1 sample corpus (synthetic)\n\nGenerated by `beat2g1 sample`: invented speakers, synthetic\n"
        "speech-like audio and SMPL-X poses for the beat2g1 stand-in body model. Same layout and file formats as\n"
        "BEAT2 (beat_english_v2.0.0); not BEAT2 data. See ../beat2g1_sample.json for what each take contains.\n")
    model_path = Path(body_model) if body_model else out / BODY_MODEL_FILE
    write_standin_body_model(model_path, body)
    (out / "beat2g1_sample.json").write_text(json.dumps({
        "sample_version": SAMPLE_VERSION, "config": asdict(config), "body_model": os.path.relpath(model_path, out),
        "body_model_config": asdict(body), "takes": takes,
    }, indent=1) + "\n")
    return root
