"""A folder of SMPL-X parameter files as a ``beat2g1 build`` source (``--motions DIR``) beside BEAT2:
:class:`MotionsSource`, a :class:`beat2g1.pipeline.source.Source`.

Files.  Every ``.npy``/``.npz`` below ``DIR`` (dotfiles skipped), read by :func:`beat2g1.smplx.load_params` (PHUMA,
AMASS, smplx-package or BEAT2 layout) with the :class:`MotionsConfig` flags.  A file's **take id** is its path below
``DIR`` without the suffix, parts joined by ``_`` and every character outside ``[A-Za-z0-9_-]`` replaced by ``_`` (so
clip ids are valid benchmark names); two files with the same take id are a discovery problem (the later one, in
path order, is quarantined).  Its **speaker** is :func:`beat2g1.smplx.speaker_of`: the folder below ``DIR`` (parts
joined by ``_``; for AMASS ``DATASET/SUBJECT/*.npz`` that is ``DATASET_SUBJECT``), or ``"motions"`` for a file
directly in ``DIR``.

Clips.  There are no words to cut at, so the segment stage cuts each file (at 30 fps, after resampling) of ``T``
frames into the fewest equal consecutive windows of at most ``SegmentConfig.max_clip_frames`` (600) frames:
``n = ceil(T / max)`` windows ``[round(k T / n), round((k + 1) T / n))``, whose lengths differ by at most one frame
(each at least ``max / 2`` when ``n > 1``).  A file shorter than ``SegmentConfig.min_clip_frames`` (60) is one clip
if it has at least :attr:`MotionsConfig.min_frames` (32, the benchmark's FGD window), else it is quarantined with
:class:`ClipTooShortError`.  Clip ids are ``{take}-{start frame:06d}`` like BEAT2's; ``emotion`` is ``"unknown"``,
the transcript empty and there are no words.

Audio.  There is none, but every dataset row carries a non-nullable 16 kHz FLAC ``audio`` column, so each clip gets
an all-zero (silent) track of the motion's length (``round(T / 30 * 16000)`` samples: the duration filter compares
like lengths and passes), flagged as such in every clip's ``provenance.audio`` (:data:`SILENT_AUDIO`) beside
``provenance.source`` (the :class:`~beat2g1.smplx.MotionSource` record, path relative to ``DIR``) and in the
manifest's ``stage_configs.motions.audio``.  Silent FLAC costs a few bytes per second.  Audio-conditioned models and
the beat-alignment metric have nothing to learn from such clips: keep motion-only datasets apart from speech.

Cache key of the segment stage: the code fingerprint of this module (the loader's included), :class:`MotionsConfig`
(flags included), the segment configuration and :func:`motion_segment_inputs`: the file's sha256, its take id,
speaker and relative path and the body model's sha256 (the exact Z-up conversion uses its rest pelvis); the retarget
and statistics stages are BEAT2's.

Split (:meth:`beat2g1.pipeline.SplitConfig.assign`, as for every source).  ``speakers``: the ``held_out`` speakers,
by default the last ``num_held_out`` (3) in natural order but never all of them, form ``val``; a folder with one
speaker (all files directly in ``DIR``) holds nothing out (every clip is ``train``, and the manifest's split says
so).  ``csv``: ``DIR/train_test_split.csv`` with columns ``id,type`` (id = take id, type one of
train/val/test/additional); unlisted files are ``unlisted``.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from beat2g1.beat2 import AUDIO_SAMPLE_RATE, SPLIT_FILE, SPLITS, Audio, SplitFileError
from beat2g1.beat2.corpus import read_split_file
from beat2g1.clip_files import UNKNOWN_EMOTION, ClipRecord, write_clip
from beat2g1.errors import ConfigurationError
from beat2g1.hashing import file_sha256
from beat2g1.pipeline.source import Discovery, Take
from beat2g1.pipeline.takes import write_take_index
from beat2g1.segment import SegmentConfig
from beat2g1.smplx import UP_AXES, BodyModel, ParamsFileError, find_params_files, load_params, speaker_of

MOTIONS_CONFIG_VERSION = 1
#: What every motion-only clip's ``provenance.audio`` (and the manifest) says about its audio column.
SILENT_AUDIO = ("silent placeholder: the source is motion only (SMPL-X parameter file); the audio column holds "
                "zeros of the motion's length")
_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


class ClipTooShortError(ParamsFileError):
    """A parameter file too short to make a clip (fewer than ``MotionsConfig.min_frames`` frames at 30 fps)."""


@dataclass(frozen=True)
class MotionsConfig:
    """How a folder of SMPL-X parameter files becomes clips (version 1); recorded in the manifest.

    Attributes:
        up_axis: ``"y"``/``"z"`` for files whose format does not fix it (``load_params(up_axis=)``), or None.
        fps: source rate for files that store none (``load_params(fps=)``), or None.
        min_frames: a file shorter than ``SegmentConfig.min_clip_frames`` is kept as one clip if it has at least
            this many frames (at 30 fps), else quarantined.
    """

    version: int = MOTIONS_CONFIG_VERSION
    up_axis: str | None = None
    fps: float | None = None
    min_frames: int = 32

    def __post_init__(self) -> None:
        if self.up_axis is not None and self.up_axis not in UP_AXES:
            raise ConfigurationError(f"MotionsConfig.up_axis: expected one of {UP_AXES} or None, got {self.up_axis!r}")
        if self.fps is not None and not (math.isfinite(self.fps) and self.fps > 0):
            raise ConfigurationError(f"MotionsConfig.fps: expected a positive frame rate or None, got {self.fps!r}")
        if self.min_frames < 2:
            raise ConfigurationError(f"MotionsConfig.min_frames: expected at least 2 frames, got {self.min_frames}")


@dataclass(frozen=True)
class MotionFile:
    """One parameter file of a ``--motions`` folder.

    Attributes:
        path: the file.
        relative: its path below the folder (POSIX), recorded in the clips' provenance.
        take: the take id (module docstring), prefix of its clip ids.
        speaker: the speaker (its folder below the folder, or ``"motions"``).
    """

    path: Path
    relative: str
    take: str
    speaker: str


@dataclass(frozen=True)
class MotionsCorpus:
    """The parameter files found under one folder: ``files`` sorted by take id, ``problems`` (take-id collisions)
    collected rather than raised."""

    root: Path
    files: tuple[MotionFile, ...]
    problems: tuple[ParamsFileError, ...]


def take_id(relative: str | os.PathLike[str]) -> str:
    """Take id of a file at ``relative`` below the folder: suffix dropped, parts joined by ``_``, characters outside
    ``[A-Za-z0-9_-]`` replaced by ``_`` (``"ACCAD/Male 1/walk.npz"`` -> ``"ACCAD_Male_1_walk"``)."""
    relative = Path(relative)
    return _UNSAFE.sub("_", "_".join((*relative.parent.parts, relative.stem)))


def discover_motions(root: str | os.PathLike[str]) -> MotionsCorpus:
    """The parameter files of a folder with their take ids and speakers (see the module docstring).

    Raises:
        ParamsFileError: ``root`` is not a folder, or holds no ``.npy``/``.npz`` file.
    """
    root = Path(root)
    if not root.is_dir():
        raise ParamsFileError(root, "folder", "does not exist or is not a folder",
                              "pass a folder of SMPL-X parameter files (.npy/.npz) to --motions")
    files, problems, taken = [], [], {}
    for path in find_params_files(root):
        relative = path.relative_to(root).as_posix()
        take = take_id(relative)
        if take in taken:
            problems.append(ParamsFileError(path, "take id", f"{take!r} is already the take id of {taken[take]}",
                                            "rename one of the files (take ids are paths with unsafe characters "
                                            "replaced by '_')"))
            continue
        taken[take] = relative
        files.append(MotionFile(path, relative, take, speaker_of(path, root)))
    if not files and not problems:
        raise ParamsFileError(root, "folder", "holds no .npy or .npz files", "pass the folder that holds the motion "
                              "files (it is searched recursively)")
    return MotionsCorpus(root, tuple(sorted(files, key=lambda f: f.take)), tuple(problems))


def read_motion_splits(root: str | os.PathLike[str]) -> dict[str, str]:
    """``take id -> split`` from ``root/train_test_split.csv`` (columns ``id,type``; type one of train, val, test,
    additional).

    Raises:
        SplitFileError: the file is missing or malformed (names the line and the fix).
    """
    path = Path(root) / SPLIT_FILE
    fix = (f"write {SPLIT_FILE} with a header 'id,type' and one row per file (id = its take id, e.g. "
           f"'subject1_walk' for subject1/walk.npz; type one of {', '.join(SPLITS)}), or use --split speakers")
    if not path.is_file():
        raise SplitFileError(path, "file", "does not exist (--split csv reads it)", fix)
    return read_split_file(path, fix)


def plan_windows(frames: int, max_frames: int) -> list[tuple[int, int]]:
    """The fewest equal consecutive windows ``[start, end)`` of at most ``max_frames`` covering ``frames`` frames:
    ``n = ceil(frames / max_frames)``, boundaries ``round(k frames / n)`` (lengths differ by at most one)."""
    count = max(1, math.ceil(frames / max_frames))
    bounds = [round(k * frames / count) for k in range(count + 1)]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def silent_audio(frames: int, fps: float = 30.0) -> Audio:
    """All-zero 16 kHz audio as long as ``frames`` motion frames: ``round(frames / fps * 16000)`` samples."""
    return Audio(np.zeros(max(1, round(frames / fps * AUDIO_SAMPLE_RATE)), dtype=np.float32), AUDIO_SAMPLE_RATE)


def motion_segment_inputs(file: MotionFile, body_model_sha256: str) -> tuple[str, ...]:
    """Everything a file's segment entry depends on besides the code and the configuration (module docstring)."""
    return file_sha256(file.path), file.take, file.speaker, file.relative, body_model_sha256


def segment_motion_file(file: MotionFile, motions: MotionsConfig, segment: SegmentConfig, body_model: BodyModel,
                        folder: Path) -> None:
    """Write the windows of one parameter file as clips, and its ``take.json``, into ``folder``.

    Raises:
        ParamsFileError: the file is unreadable or of an unknown convention.
        ClipTooShortError: it has fewer frames than a clip needs.
    """
    motion, source = load_params(file.path, up_axis=motions.up_axis, fps=motions.fps, body_model=body_model)
    source = replace(source, path=file.relative)
    frames = motion.num_frames
    shortest = min(segment.min_clip_frames, motions.min_frames)
    if frames < shortest:
        raise ClipTooShortError(file.path, "frames", f"has {frames} frames at {motion.mocap_frame_rate} fps (after "
                                f"resampling); a clip needs at least {shortest}",
                                "leave the file out, or lower MotionsConfig.min_frames")
    clips = []
    for start, end in plan_windows(frames, segment.max_clip_frames):
        record = ClipRecord(clip_id=f"{file.take}-{start:06d}", take=file.take, speaker=file.speaker,
                            emotion=UNKNOWN_EMOTION, split=None, start_frame=start, end_frame=end, words=(),
                            reasons=())
        write_clip(folder, record, motion.slice(start, end), silent_audio(end - start, segment.fps),
                   extra={"source": source.to_dict(), "audio": SILENT_AUDIO})
        clips.append(record.clip_id)
    write_take_index(folder, clips, [])



@dataclass(frozen=True)
class MotionsSource:
    """A folder of SMPL-X parameter files, read with ``config`` (module docstring)."""

    root: str | os.PathLike[str]
    config: MotionsConfig = MotionsConfig()
    kind = "smplx-params"
    code = ("beat2g1.pipeline.motions",)
    covers = "the file, its take id, speaker and path, the body model"

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root).absolute())  # workers may run elsewhere (Source)

    def discover(self) -> Discovery:
        corpus = discover_motions(self.root)
        return Discovery(tuple(Take(f.take, f.speaker, f) for f in corpus.files), corpus.problems)

    def listed_splits(self, takes: Sequence[Take]) -> Mapping[str, str]:
        return read_motion_splits(self.root)

    def segment_config(self, segment: SegmentConfig) -> dict:
        return {"source": self.kind, "motions": asdict(self.config), "segment": asdict(segment)}

    def segment_inputs(self, take: Take, body_model_sha256: str) -> tuple[str, ...]:
        return motion_segment_inputs(take.files, body_model_sha256)

    def segment(self, take: Take, segment: SegmentConfig, folder: Path, body_model: Callable[[], Any]) -> None:
        segment_motion_file(take.files, self.config, segment, body_model(), folder)

    def describe(self) -> dict:
        return {"kind": self.kind, **asdict(self.config), "audio": SILENT_AUDIO}
