"""Fixture result files written programmatically: result JSON + per-clip Parquet (+ optional animated WebP or a
preview video with speech)."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from leaderboard.columns import declared_columns

ENCODER_A = "a" * 64
ENCODER_B = "b" * 64
MANIFEST = "c" * 64
CLIPS = "d" * 64

#: The declared metrics, from the checked-in schema (generated from the benchmark's declarations).
METRICS = declared_columns()
#: Fixture values of the paper's metrics (a metric declared later gets 1.0).
DEFAULT_VALUES = {"fgd": 2.5, "delta_div": 0.3, "mm": 1.5, "delta_ba": 0.1, "delta_jerk": 9.0, "foot_error": 0.008,
                  "contact_sliding": 0.05, "ms_per_frame": 6.0, "peak_ram_delta_mb": 1800.0, "zmp_outside": 0.05,
                  "over_limit": 0.1}
#: A result file written by benchmark version 1 (the pristine code before the physical metrics): ``beat2g1
#: score`` of the mean-pose baseline on the sample build, with a stand-in FGD encoder (sha256 ``f...f``).
STORED_V1 = Path(__file__).parent / "data" / "v1" / "mean-pose-v1.json"
#: A result file written by benchmark version 2 (the code at 69d6e31): the demo's mean-pose row (entry id and per-clip
#: file renamed ``mean-pose-v2``, preview animations left out).
STORED_V2 = Path(__file__).parent / "data" / "v2" / "mean-pose-v2.json"


def metric(key: str, value: float | None) -> dict[str, Any]:
    """A valid metric object for ``key``."""
    column = next(c for c in METRICS if c.key == key)
    return {"label": column.label, "group": column.group, "direction": column.direction, "unit": column.unit,
            "value": value,
            "interval": None if value is None else [value * 0.9, value * 1.1],
            "interval_method": None if value is None else "cluster bootstrap over takes, 1000 resamples, seed 0",
            "n": None if value is None else 8, "version": 1, "parameters": {"fps": 30},
            "source": "self-reported" if column.group == "efficiency" else "measured",
            "note": "not computed" if value is None else None}


def webp(path: Path) -> Path:
    """A tiny 3-frame animated WebP (cv2.imwriteanimation)."""
    import cv2

    animation = cv2.Animation()
    animation.frames = [np.full((24, 32, 3), 60 * k, np.uint8) for k in range(3)]
    animation.durations = [120, 120, 120]
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwriteanimation(str(path), animation)
    return path


def per_clip(path: Path, clips: int = 8, seed: int = 0) -> str:
    """Write a per-clip Parquet file; return its sha256."""
    rng = np.random.default_rng(seed)
    columns: dict[str, Any] = {"clip_id": [f"2_scott_0_{k}_{k}_0" for k in range(clips)],
                               "take": [f"2_scott_0_{k}_{k}" for k in range(clips)],
                               "speaker": ["2_scott"] * clips, "frames": np.full(clips, 200, np.int64)}
    for name in ("div", "ref_div", "ba", "ref_ba", "jerk", "ref_jerk", "foot_error", "contact_sliding", "mm"):
        columns[name] = rng.uniform(0.1, 1.0, clips)
    columns["mm"][0] = np.nan
    pq.write_table(pa.table(columns), path)
    return hashlib.sha256(path.read_bytes()).hexdigest()


def result_document(entry_id: str, *, kind: str = "submission", method: str | None = None,
                    values: dict[str, float | None] | None = None, benchmark_version: int = 1,
                    encoder: str = ENCODER_A, complete: bool = True) -> dict[str, Any]:
    """A valid result document (format version 1) without its files."""
    vals = {**DEFAULT_VALUES, **(values or {})}
    return {
        "result_format_version": 1,
        "benchmark_version": benchmark_version,
        "entry": {"id": entry_id, "kind": kind, "method": method or f"Method {entry_id}", "authors": ["A. Author"],
                  "url": "https://example.org/paper", "representation": "frames39", "samples_per_input": 20,
                  "seeds": [0, 1], "training_data": "sample train split", "hardware": "laptop CPU",
                  "submission_sha256": "e" * 64},
        "dataset": {"manifest_sha256": MANIFEST, "split": "val", "clip_ids_sha256": CLIPS, "clips_in_split": 8,
                    "frames_in_split": 1600},
        "encoder": {"sha256": encoder, "version": 1, "window_frames": 32, "hop_frames": 16, "latent_dim": 64,
                    "trained_on": {"manifest_sha256": MANIFEST, "split": "train"}, "recipe": {"epochs": 10}},
        "coverage": {"clips_scored": 8 if complete else 4, "clips_in_split": 8,
                     "frames_scored": 1600 if complete else 800, "fraction": 1.0 if complete else 0.5,
                     "complete": complete},
        "metrics": {c.key: metric(c.key, vals.get(c.key, 1.0)) for c in METRICS},
        "statistics": {"prediction": {"div": 0.41, "ba": 0.23, "jerk": 12.0, "zmp_outside": 0.05, "over_limit": 0.1},
                       "reference": {"div": 0.40, "ba": 0.25, "jerk": 8.0, "zmp_outside": 0.0, "over_limit": 0.0}},
        "code": {"beat2g1_version": "0.1.0", "git_commit": None, "python": "3.11.7", "numpy": "2.1",
                 "torch": None, "platform": "Linux-x86_64"},
        "per_clip": {"file": f"{entry_id}.clips.parquet", "sha256": "0" * 64},
        "previews": [],
    }


#: The preview video's clip: 18 frames at 15 fps (1.2 s) with a tone as its speech.
VIDEO_FRAMES, VIDEO_FPS = 18, 15.0


def video(folder: Path, clip: str) -> dict[str, Any]:
    """A preview video ``<clip>.mp4`` (+ ``.jpg`` poster) as ``beat2g1 score`` writes one, drawn as the stick figure
    (no OpenGL needed: the page embeds the file whatever drew it); returns its preview record."""
    from beat2g1.render import Panel, RenderConfig, render_video
    from beat2g1.render.gl import GLChoice
    from beat2g1.robot import load_g1
    from benchmark.scoring.run import preview_entry

    robot = load_g1()
    qpos = np.tile(np.concatenate([robot.standing_root_position, [1.0, 0.0, 0.0, 0.0],
                                   robot.standing_joint_positions]), (VIDEO_FRAMES, 1))
    qpos[:, 7 + robot.joint_index("right_elbow_joint")] = np.linspace(0.0, 1.2, VIDEO_FRAMES)
    tone = 0.2 * np.sin(2 * np.pi * 220.0 * np.arange(int(16000 * VIDEO_FRAMES / VIDEO_FPS)) / 16000)
    rendered = render_video(folder / f"{clip}.mp4", [Panel(label="prediction", qpos=qpos, fps=VIDEO_FPS),
                                                     Panel(label="reference", qpos=qpos, fps=VIDEO_FPS)],
                            robot=robot, audio=tone, words=[("hello", 0.1, 0.6)],
                            config=RenderConfig(width=192, height=128, fps=VIDEO_FPS), poster=True, progress=False,
                            gl=GLChoice(backend=None, reason="fixture"))
    return preview_entry(clip, rendered, folder.parent)


def write_result(folder: Path, entry_id: str, *, name: str | None = None, preview: bool = False,
                 with_video: bool = False, document: dict[str, Any] | None = None, **kwargs: Any) -> Path:
    """Write ``NAME.json`` + ``NAME.clips.parquet`` (+ ``NAME.previews/<clip>.webp`` with ``preview``, a preview
    video with ``with_video``) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    name = name or entry_id
    doc = copy.deepcopy(document) if document is not None else result_document(entry_id, **kwargs)
    doc["per_clip"]["file"] = f"{name}.clips.parquet"
    doc["per_clip"]["sha256"] = per_clip(folder / f"{name}.clips.parquet", seed=0)
    if preview:
        clip = "2_scott_0_1_1_0"
        webp(folder / f"{name}.previews" / f"{clip}.webp")
        doc["previews"] = [{"clip_id": clip, "file": f"{name}.previews/{clip}.webp",
                            "caption": "prediction (left) beside the reference (right)"}]
    if with_video:
        doc["previews"] = [*doc.get("previews", []), video(folder / f"{name}.previews", "2_scott_0_1_1_1")]
    path = folder / f"{name}.json"
    path.write_text(json.dumps(doc, indent=1, ensure_ascii=False), encoding="utf-8")
    return path


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    """An empty folder for result files."""
    folder = tmp_path / "results"
    folder.mkdir()
    return folder
