"""The cached per-take stages of ``beat2g1 build``, run by any executor on one take at a time.

========== ======================================================= ================================
stage      computes (cached output)                                 key inputs
========== ======================================================= ================================
segment    read the take + pause segmentation (clip npz/wav/json)   sha256 of the take's three files
retarget   SMPL-X FK -> targets -> mink IK -> canonicalise -> 39-D  segment key, clip id, body model
statistics every quality filter's statistics (row.json)             retarget key, audio length
========== ======================================================= ================================

For a folder of SMPL-X parameter files (``beat2g1 build --motions``) the segment stage is
:func:`beat2g1.pipeline.motions.run_motion`'s (load, resample, cut into equal windows, silent audio); the
retarget and statistics stages are the same (:func:`run_clip_stages`).

Every key also holds the stage name, its code version and its configuration, so changing a stage's
configuration re-runs that stage and the ones after it, nothing before.  SMPL-X kinematics,
retargeting, canonicalisation and encoding share one cached stage because their intermediate results
(55 joint frames per motion frame) are far larger than the qpos they produce and cheap to recompute.
Decisions, the split, the shards and the manifest are computed by the build from these entries.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import mink
import numpy as np
import soundfile

from beat2g1.beat2 import Beat2Error, TakeFiles, load_take
from beat2g1.clip_files import read_clip, write_clip
from beat2g1.hashing import file_sha256
from beat2g1.motion import RobotMotion, encode
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.retarget import RetargetConfig, Retargeter
from beat2g1.segment import SegmentConfig, segment_take
from beat2g1.smplx import BodyModel, load_body_model
from filters import ClipKinematics, FilterConfig, clip_statistics
from filters.statistics import STATISTICS_VERSION

if TYPE_CHECKING:
    from beat2g1.pipeline.motions import MotionsConfig

SEGMENT_VERSION = 1
RETARGET_VERSION = 1
STAGES = ("segment", "retarget", "statistics")


@dataclass(frozen=True)
class Job:
    """What every take is processed with (picklable: sent to process-pool and Ray workers)."""

    cache_root: str
    segment: SegmentConfig
    retarget: RetargetConfig
    filters: FilterConfig
    body_model: str
    body_model_sha256: str
    motions: MotionsConfig | None = None  # loader flags of a `--motions` build; None for BEAT2

    def segment_key(self, file_hashes: tuple[str, ...]) -> str:
        return stage_key("segment", SEGMENT_VERSION, asdict(self.segment), *file_hashes)

    def retarget_key(self, segment_key: str, clip_id: str) -> str:
        return stage_key("retarget", RETARGET_VERSION, asdict(self.retarget), segment_key, clip_id,
                         self.body_model_sha256)

    def statistics_key(self, retarget_key: str) -> str:
        return stage_key("statistics", STATISTICS_VERSION, self.filters.statistic_parameters(), retarget_key)


@dataclass(frozen=True)
class ClipEntry:
    clip_id: str
    segment_key: str
    retarget_key: str
    statistics_key: str


@dataclass(frozen=True)
class Quarantined:
    """A take or clip that failed a stage: where, the error type and its message."""

    stage: str
    item: str
    error_type: str
    message: str


@dataclass(frozen=True)
class TakeResult:
    take: str
    speaker: str
    clips: tuple[ClipEntry, ...] = ()
    quarantined: tuple[Quarantined, ...] = ()
    ran: dict[str, int] = field(default_factory=dict)  # stage -> entries computed (not found in the cache)
    dropped: tuple[dict, ...] = ()  # word runs segmentation could not turn into clips


def take_hashes(files: TakeFiles) -> tuple[str, ...]:
    """Content hashes of a take's motion, audio and alignment files."""
    return tuple(file_sha256(path) for path in (files.motion, files.audio, files.textgrid))


_RETARGETERS: dict[tuple[str, RetargetConfig], Retargeter] = {}


def _retargeter(job: Job) -> Retargeter:
    """One retargeter per worker process and configuration (building the IK problem takes ~0.1 s)."""
    key = (job.body_model, job.retarget)
    if key not in _RETARGETERS:
        _RETARGETERS[key] = Retargeter(load_body_model(job.body_model), job.retarget)
    return _RETARGETERS[key]


def worker_body_model(job: Job) -> BodyModel:
    """The body model of ``job``, loaded once per worker process (the one its retargeter uses)."""
    return _retargeter(job).body_model


def _segment(files: TakeFiles, job: Job, cache: StageCache, key: str) -> None:
    take = load_take(files)
    clips, plan = segment_take(take, job.segment)
    with cache.writing("segment", key) as folder:
        for clip in clips:
            write_clip(folder, clip.record, clip.motion, clip.audio)
        dropped = [{"start": d.start, "end": d.end, "words": [w.text for w in d.words], "reason": d.reason}
                   for d in plan.dropped]
        (folder / "take.json").write_text(json.dumps(
            {"clips": [c.record.clip_id for c in clips], "dropped": dropped}, indent=1) + "\n")


def _retarget(job: Job, cache: StageCache, segment_dir, clip_id: str, key: str) -> None:
    _, motion, _ = read_clip(segment_dir / f"{clip_id}.json")
    result = _retargeter(job)(motion)
    robot = result.motion
    frames = encode(robot.root_pos, robot.root_quat_wxyz, robot.q, robot.fps)
    with cache.writing("retarget", key) as folder:
        with open(folder / "motion.npz", "wb") as handle:
            np.savez(handle, qpos=robot.qpos, frames39=frames, fps=np.float64(robot.fps), **result.contacts.to_arrays())
        (folder / "report.json").write_text(json.dumps(result.report.to_dict(), indent=1) + "\n")


def load_retargeted(cache: StageCache, key: str) -> tuple[RobotMotion, np.ndarray, np.ndarray]:
    """A retarget entry's canonical motion, its 39-D frames and the subject's foot contacts ``(T, 4)``."""
    with np.load(cache.path("retarget", key) / "motion.npz") as data:
        return (RobotMotion.from_qpos(data["qpos"], float(data["fps"])), data["frames39"].copy(),
                data["contacts"].astype(bool))


def _statistics(job: Job, cache: StageCache, segment_dir, clip_id: str, retarget_key: str, key: str) -> None:
    motion = load_retargeted(cache, retarget_key)[0]
    audio_seconds = soundfile.info(str(segment_dir / f"{clip_id}.wav")).duration
    row = clip_statistics(ClipKinematics.from_motion(motion, audio_seconds), job.filters)
    with cache.writing("statistics", key) as folder:
        (folder / "row.json").write_text(json.dumps({"audio_seconds": audio_seconds, **row}) + "\n")


def run_take(files: TakeFiles, job: Job) -> TakeResult:
    """Run (or find in the cache) every stage for one take; failures are quarantined, never raised."""
    cache, take, speaker = StageCache(job.cache_root), str(files.take_id), files.take_id.speaker
    ran: Counter = Counter()
    try:
        segment_key = job.segment_key(take_hashes(files))
        if not cache.has("segment", segment_key):
            _segment(files, job, cache, segment_key)
            ran["segment"] += 1
    except (Beat2Error, ValueError, OSError) as error:
        failure = Quarantined("segment", take, type(error).__name__, str(error))
        return TakeResult(take, speaker, quarantined=(failure,), ran=dict(ran))
    entries, quarantined, dropped = run_clip_stages(job, cache, segment_key, ran)
    return TakeResult(take, speaker, entries, quarantined, dict(ran), dropped)


def run_clip_stages(job: Job, cache: StageCache, segment_key: str,
                    ran: Counter) -> tuple[tuple[ClipEntry, ...], tuple[Quarantined, ...], tuple[dict, ...]]:
    """Retarget and statistics stages (run or found in the cache) for every clip of a segment entry; counts what
    ran into ``ran``.  Returns the clips' entries, the quarantined clips and the segment's dropped word runs."""
    segment_dir = cache.path("segment", segment_key)
    index = json.loads((segment_dir / "take.json").read_text())
    entries, quarantined = [], []
    for clip_id in index["clips"]:
        retarget_key = job.retarget_key(segment_key, clip_id)
        statistics_key = job.statistics_key(retarget_key)
        stage = "retarget"
        try:
            if not cache.has("retarget", retarget_key):
                _retarget(job, cache, segment_dir, clip_id, retarget_key)
                ran["retarget"] += 1
            stage = "statistics"
            if not cache.has("statistics", statistics_key):
                _statistics(job, cache, segment_dir, clip_id, retarget_key, statistics_key)
                ran["statistics"] += 1
        except (ValueError, OSError, KeyError, mink.NoSolutionFound) as error:
            quarantined.append(Quarantined(stage, clip_id, type(error).__name__, str(error)))
            continue
        entries.append(ClipEntry(clip_id, segment_key, retarget_key, statistics_key))
    return tuple(entries), tuple(quarantined), tuple(index["dropped"])
