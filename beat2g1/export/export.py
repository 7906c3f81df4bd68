"""Exporting clips to a tracker's format with their speech: the source-agnostic driver.

For every :class:`ExportClip` the chosen format's motion file ``<name><suffix>`` per motion (``<clip_id>`` for one
motion per clip, ``<clip_id>.<k>`` for sample ``k`` of several), ``<clip_id>.wav`` (16-bit PCM, 16 kHz mono: the
dataset's FLAC samples, which lie on the 16-bit grid, so the WAV holds them exactly) and ``<clip_id>.json`` (words and
times in seconds from the clip onset, transcript, source take and frame range, the robot asset's sha256, the export
configuration and every file's sha256); then ``export_manifest.json`` lists every file with its sha256 and size.

Everything is written into a hidden folder beside ``out`` and moved into place by one rename at the end, so a
failure leaves ``out`` as it was; clips are processed one at a time, so memory does not grow with their number.
Nothing time- or host-dependent is written: the same inputs give the same bytes.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import soundfile as sf

from beat2g1 import __version__
from beat2g1.atomic import atomic_path
from beat2g1.errors import ExportError
from beat2g1.export.formats import ExportFormat, format_named, motion_file, output_fps
from beat2g1.hashing import file_sha256
from beat2g1.robot import G1, ROBOT_NAME

EXPORT_MANIFEST = "export_manifest.json"
EXPORT_VERSION = 1
AUDIO_SAMPLE_RATE = 16000


@dataclass(frozen=True)
class ExportConfig:
    """What an export writes (recorded in every ``<clip>.json`` and the manifest).

    Attributes:
        format: a name in :data:`beat2g1.export.FORMATS`.
        fps: output frame rate (frames/s); None: the format's default (mjlab 50, others the native 30).
        samples: motions per input exported from a submission: an int, or "all" (a dataset has one per clip).
    """

    format: str
    fps: float | None = None
    samples: int | str = 1
    version: int = EXPORT_VERSION

    def __post_init__(self) -> None:
        try:
            format_named(self.format)
        except ValueError as error:
            raise ExportError(str(error)) from None
        if self.fps is not None and (not np.isfinite(float(self.fps)) or float(self.fps) <= 0.0):
            raise ExportError(f"--fps: expected a positive frame rate in frames per second, got {self.fps}")
        if self.samples != "all" and (not isinstance(self.samples, int) or self.samples < 1):
            raise ExportError(f"--samples: expected a positive number of samples per input or 'all', "
                              f"got {self.samples!r}")

    @property
    def export_format(self) -> ExportFormat:
        return format_named(self.format)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class ExportMotion:
    """One motion of a clip: its file stem, the submission sample index (0 for a dataset clip) and
    ``qpos (T, 36)`` (xyz m, quaternion wxyz, 29 joints rad) at the clip's rate."""

    name: str
    sample: int
    qpos: np.ndarray


@dataclass(frozen=True, eq=False)
class ExportClip:
    """A clip's motions and speech, whatever their source.

    Attributes:
        clip_id, speaker, take: identifiers; ``start_frame``/``end_frame`` the source frame range ``[start, end)``.
        transcript: the clip's text; ``words``: ``(text, start s, end s)`` from the clip onset.
        audio: mono float samples at ``sample_rate`` (must be 16 kHz).
        fps: the motions' frame rate (frames/s).
        motions: the motions to write.
        source: JSON-able record of where the clip came from.
    """

    clip_id: str
    speaker: str
    take: str
    start_frame: int
    end_frame: int
    transcript: str
    words: tuple[tuple[str, float, float], ...]
    audio: np.ndarray
    sample_rate: int
    fps: float
    motions: tuple[ExportMotion, ...]
    source: Mapping = field(default_factory=dict)


@dataclass(frozen=True)
class ExportReport:
    """What an export wrote: the folder, the clip ids, every file (relative path) and the seconds it took."""

    out: Path
    clips: tuple[str, ...]
    files: tuple[str, ...]
    seconds: float


def check_output(out: str | os.PathLike[str], overwrite: bool) -> Path:
    """``out`` as a path, refused (:class:`ExportError` naming ``--out``) when it is a file, or a folder with
    anything in it unless ``overwrite``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out: {out} is a file, not a folder; pass a new or empty folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise ExportError(f"--out: {out} is not empty; pass an empty folder or --overwrite to replace its contents")
    return out


def _write_wav(path: Path, clip: ExportClip) -> None:
    if int(clip.sample_rate) != AUDIO_SAMPLE_RATE:
        raise ExportError(f"clip {clip.clip_id!r}: audio is {clip.sample_rate} Hz, the export writes "
                          f"{AUDIO_SAMPLE_RATE} Hz; resample it first")
    with atomic_path(path) as tmp:
        sf.write(tmp, np.asarray(clip.audio, dtype=np.float32), AUDIO_SAMPLE_RATE, subtype="PCM_16", format="WAV")


def _write_json(path: Path, record: Mapping) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(record, indent=1, sort_keys=True, allow_nan=False) + "\n")


def _export_clip(stage: Path, clip: ExportClip, config: ExportConfig, robot: G1, source: Mapping) -> list[str]:
    fmt = config.export_format
    try:
        fps = output_fps(fmt, config.fps, clip.fps)
    except ValueError as error:
        raise ExportError(str(error)) from None
    motions = []
    for motion in clip.motions:
        path = motion_file(stage, motion.name, fmt)
        try:
            frames = fmt.write(path, motion.qpos, clip.fps, fps, robot)
        except ValueError as error:
            raise ExportError(f"clip {clip.clip_id!r} ({motion.name}): {error}") from None
        motions.append({"file": path.name, "sample": motion.sample, "frames": frames, "fps": fps,
                        "sha256": file_sha256(path)})
    wav = stage / f"{clip.clip_id}.wav"
    _write_wav(wav, clip)
    record = {
        "clip_id": clip.clip_id, "speaker": clip.speaker, "take": clip.take,
        "source_frames": {"start": clip.start_frame, "end": clip.end_frame, "fps": clip.fps},
        "transcript": clip.transcript,
        "words": [{"text": t, "start": s, "end": e} for t, s, e in clip.words],
        "audio": {"file": wav.name, "sample_rate": AUDIO_SAMPLE_RATE, "samples": int(len(clip.audio)),
                  "sha256": file_sha256(wav)},
        "motions": motions, "format": fmt.name,
        "robot": {"name": ROBOT_NAME, "asset_sha256": robot.asset.sha256},
        "export_config": config.to_dict(), "source": {**source, **clip.source},
    }
    _write_json(stage / f"{clip.clip_id}.json", record)
    return [m["file"] for m in motions] + [wav.name, f"{clip.clip_id}.json"]


def export_clips(clips: Iterable[ExportClip], out: str | os.PathLike[str], config: ExportConfig, robot: G1,
                 source: Mapping | None = None, overwrite: bool = False) -> ExportReport:
    """Export ``clips`` into ``out`` (module docstring); ``source`` is recorded in every clip's JSON and the manifest.

    Raises:
        ExportError: ``out`` is a file or not empty (without ``overwrite``), a bad rate, no clips, a clip that
            cannot be written; ``out`` is then left as it was.
    """
    start = time.perf_counter()
    out = check_output(out, overwrite).absolute()
    source = dict(source or {})
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.export-"))
    try:
        files, ids = [], []
        for clip in clips:
            if clip.clip_id in ids:
                raise ExportError(f"clip {clip.clip_id!r} given twice; pass each clip id once")
            files += _export_clip(stage, clip, config, robot, source)
            ids.append(clip.clip_id)
        if not ids:
            raise ExportError("no clips to export: check --split and --clips")
        manifest = {
            "export_version": EXPORT_VERSION, "beat2g1_version": __version__, "format": config.format,
            "export_config": config.to_dict(), "source": source,
            "robot": {"name": ROBOT_NAME, "asset_sha256": robot.asset.sha256, "body_names": list(robot.body_names),
                      "joint_names": list(robot.joint_names)},
            "clips": ids,
            "files": [{"path": name, "sha256": file_sha256(stage / name), "bytes": (stage / name).stat().st_size}
                      for name in sorted(files)],
        }
        _write_json(stage / EXPORT_MANIFEST, manifest)
        _publish(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return ExportReport(out, tuple(ids), tuple(sorted(files)) + (EXPORT_MANIFEST,), time.perf_counter() - start)


def _publish(stage: Path, out: Path) -> None:
    """Move ``stage`` to ``out`` by rename; a previous ``out`` (empty, or replaced with --overwrite) goes last."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.old-"))
        os.replace(out, old / "previous")
    os.replace(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
