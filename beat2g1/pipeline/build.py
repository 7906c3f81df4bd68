"""``beat2g1 build``: a source (BEAT2, the sample, a folder of SMPL-X parameter files) in, a versioned, sharded
robot-space dataset out.

discover -> [segment -> retarget (SMPL-X FK, IK, canonicalise, 39-D encode) -> statistics] per take on an
executor, each stage cached by content (:mod:`beat2g1.pipeline.stages`) -> decide -> split -> shards ->
manifest, and ``statistics.parquet`` of every clip (kept and dropped) for ``beat2g1 ablate``.  The source
(:class:`beat2g1.pipeline.source.Source`) finds the takes, lists its own splits and computes the first stage; the
rest is the same for every source.  A failed take or clip is quarantined in ``run_report.json`` with its stage,
error type and message; the run goes on; a bug stops it (:mod:`beat2g1.quarantine`).  A take that runs past the
time limit (``time_limit_s``, default :data:`~beat2g1.pipeline.executors.DEFAULT_TIME_LIMIT_S`) or whose worker
dies is quarantined at stage ``"executor"`` (``TimeLimitExceeded`` / ``WorkerDied``); the entries it published
before are kept.  Everything after the cached stages is a deterministic function of the cache entries and the
configuration, so a killed and resumed build writes the same bytes as an uninterrupted one.
"""

from __future__ import annotations

import functools
import json
import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from beat2g1 import __version__
from beat2g1.atomic import atomic_path
from beat2g1.beat2 import load_audio
from beat2g1.clip_files import ClipRecord
from beat2g1.dataset import DatasetClip, build_manifest, write_manifest, write_shards
from beat2g1.dataset.card import CardInputs, filter_drops, write_card
from beat2g1.errors import ConfigurationError
from beat2g1.hashing import file_sha256
from beat2g1.pipeline.cache import StageCache
from beat2g1.pipeline.clip_rows import read_row
from beat2g1.pipeline.executors import DEFAULT_TIME_LIMIT_S, make_executor
from beat2g1.pipeline.retargeting import REPORT_FILE, load_retargeted
from beat2g1.pipeline.source import Source, Take, speaker_order
from beat2g1.pipeline.stages import STAGE_NAMES, STAGES, ClipEntry, Job, StageTally, TakeResult, make_job, run_take
from beat2g1.pool import Unfinished
from beat2g1.progress import StageProgress
from beat2g1.quarantine import Quarantined
from beat2g1.retarget import preset
from beat2g1.retarget.report import contact_summary
from beat2g1.robot import load_g1, resolve_g1_asset
from beat2g1.segment import SegmentConfig
from filters import FilterConfig, StatisticsTable, decide, load_config

BUILD_CONFIG_VERSION = 1


@dataclass(frozen=True)
class SplitConfig:
    """Train/validation split (version 1), the same for every source.

    ``method = "speakers"``: speaker-held-out, the paper's protocol: ``held_out`` speakers form ``val``, all
    others ``train``; by default the last ``num_held_out`` speakers in natural order (BEAT2: the highest speaker
    ids), but never all of them: a source with one speaker holds nothing out (every clip is ``train``, and the
    manifest's split says so).  ``method = "csv"``: the source's own split file (:meth:`Source.listed_splits`,
    BEAT2's ``train_test_split.csv``: train/val/test/additional); takes it does not list are ``unlisted``.
    """

    version: int = 1
    method: str = "speakers"
    held_out: tuple[str, ...] = ()
    num_held_out: int = 3

    def assign(self, takes: Sequence[Take], source: Source) -> tuple[dict[str, str], dict]:
        """``{take id: split}`` of ``source``'s ``takes`` and the description recorded in the manifest.

        Raises:
            ConfigurationError: an unknown method, or a held-out speaker the source does not have.
        """
        if self.method == "csv":
            listed = source.listed_splits(takes)
            return {take.id: listed.get(take.id, "unlisted") for take in takes}, {"method": "csv"}
        if self.method != "speakers":
            raise ConfigurationError(f"split.method: expected 'speakers' or 'csv', got {self.method!r}")
        speakers = speaker_order([take.speaker for take in takes])
        count = min(self.num_held_out, len(speakers) - 1) if len(speakers) > 1 else 0
        held_out = tuple(self.held_out) or tuple(speakers[len(speakers) - count:])
        unknown = sorted(set(held_out) - set(speakers))
        if unknown:
            raise ConfigurationError(f"split.held_out: speaker {unknown[0]!r} is not a speaker of the source "
                                     f"({', '.join(speakers)})")
        info = {"method": "speakers", "val_speakers": list(held_out),
                "train_speakers": [s for s in speakers if s not in held_out]}
        if not held_out:
            info["note"] = (f"one speaker ({', '.join(speakers)}): nothing is held out, every clip is train; give "
                            "each speaker's takes their own speaker (for parameter files: their own folder), or use "
                            "--split csv")
        return {take.id: "val" if take.speaker in held_out else "train" for take in takes}, info


@dataclass(frozen=True)
class BuildConfig:
    """Everything a build depends on besides its inputs (version 1); recorded in the manifest."""

    version: int = BUILD_CONFIG_VERSION
    dataset_version: str = "0.1.0"
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    retarget_preset: str = "default"
    filters_config: str | None = None  # TOML path; None: filters/defaults.toml
    split: SplitConfig = field(default_factory=SplitConfig)
    shard_bytes: int = 256 * 2**20


@dataclass(frozen=True)
class BuildReport:
    out: Path
    takes: int
    clips: int
    kept: int
    ran: dict[str, int]
    cached: dict[str, int]
    quarantined: tuple
    split: dict
    dropped: dict[str, tuple[str, ...]]  # clip id -> the filters that dropped it
    contacts: dict[str, float] = field(default_factory=dict)  # contact preservation over the kept clips
    stages: dict[str, dict] = field(default_factory=dict)  # stage -> ran, cached, failed, seconds, cpu_seconds


def _job(source: Source, config: BuildConfig, cache: Path, body_model: str) -> tuple[Job, FilterConfig]:
    filters = load_config(config.filters_config)
    return make_job(cache_root=str(cache.absolute()), source=source, segment=config.segment,
                    retarget=preset(config.retarget_preset), filters=filters,
                    body_model=str(Path(body_model).resolve()), body_model_sha256=file_sha256(body_model),
                    robot_files=resolve_g1_asset().files()), filters


def dry_run(source: Source, out: str | os.PathLike[str], body_model: str,
            config: BuildConfig = BuildConfig()) -> list[str]:
    """Lines saying, per stage, what a build would run and why (no cache entry for its key) or reuse."""
    found = source.discover()
    job, _ = _job(source, config, Path(out) / "cache", body_model)
    walked = [run_take(take, job, dry=True) for take in found.takes]
    covers = {stage.name: stage.covers(job) for stage in STAGES}
    lines = []
    for result in walked:
        for step in result.steps:
            after = "; its clips' later stages run after it" if step.stage == STAGE_NAMES[0] else ""
            lines.append(f"{step.stage:10s} {step.item}: run (no entry for key {step.key[:12]} of its code, "
                         f"libraries, assets, config and {covers[step.stage]}: one of them changed, or it never "
                         f"ran){after}")
    counts: Counter = Counter()
    for result in walked:
        for name, tally in result.tallies.items():
            counts[f"{name} cached"] += tally.cached
        counts.update(f"{step.stage} run" for step in result.steps)
    lines.append("summary: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()) if v) +
                 "; decide, split, shards and manifest always run (they read the cache)")
    return lines


def build(source: Source, out: str | os.PathLike[str], body_model: str, config: BuildConfig = BuildConfig(),
          workers: int | None = None, executor: str = "local", address: str | None = None,
          progress: bool = True, time_limit_s: float | None = DEFAULT_TIME_LIMIT_S) -> BuildReport:
    """Build the dataset of ``source`` into ``out`` (cache in ``out/cache``); see the module docstring.  The
    manifest records the source (``stage_configs.source``: :meth:`Source.describe`) and every stage's identity;
    ``run_report.json`` the time limit per take (seconds; None: none).

    Raises:
        InputFileError: the source itself is unusable (no such folder, nothing in it).
        ConfigurationError: the split cannot be made (an unknown held-out speaker, no split file for ``csv``).
    """
    out = Path(out)
    found = source.discover()
    job, filters = _job(source, config, out / "cache", body_model)
    splits, split_info = config.split.assign(found.takes, source)
    results = _run(found.takes, functools.partial(run_take, job=job), workers, executor, address, progress,
                   time_limit_s)
    problems = [Quarantined.of("discover", str(p.path), p).to_dict() for p in found.problems]
    return _assemble(out, len(found.takes), problems, job, filters, config, splits, split_info, results,
                     time_limit_s)


def _run(takes: Sequence[Take], task, workers: int | None, executor: str, address: str | None,
         progress: bool, time_limit_s: float | None) -> list[TakeResult]:
    """``task(take)`` for every take on the executor, with progress per stage; results sorted by take (a take the
    executor could not finish: a result that quarantines it at stage ``"executor"``)."""
    workers = workers or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()) or 1
    results: list[TakeResult] = []
    stream = make_executor(executor, workers, address, time_limit_s).map(task, takes)
    with StageProgress(STAGE_NAMES, {STAGE_NAMES[0]: len(takes)}, enabled=progress) as bar:
        for result in stream:
            if isinstance(result, Unfinished):
                take = result.item
                result = TakeResult(take.id, take.speaker, quarantined=(
                    Quarantined("executor", take.id, result.error_type, f"take {take.id!r} {result.message}"),))
            results.append(result)
            bar.advance(STAGE_NAMES[0])
            for stage in STAGE_NAMES[1:]:
                bar.advance(stage, len(result.clips), grow=True)
    results.sort(key=lambda r: r.take)
    return results


def unique_clips(results: list[TakeResult]) -> tuple[list[ClipEntry], list[Quarantined]]:
    """The clips of ``results`` (sorted by take) sorted by clip id, each id once: a clip whose id an earlier take
    already gave is quarantined at stage ``"assemble"`` (a dataset's clip ids are unique), never an abort."""
    owner: dict[str, str] = {}
    entries, duplicates = [], []
    for result in results:
        for entry in result.clips:
            if entry.clip_id in owner:
                duplicates.append(Quarantined(
                    "assemble", entry.clip_id, "DuplicateClipId",
                    f"clip id {entry.clip_id!r} of take {result.take!r} is already the id of a clip of take "
                    f"{owner[entry.clip_id]!r}; the first is kept. Rename or remove the copied take"))
                continue
            owner[entry.clip_id] = result.take
            entries.append(entry)
    return sorted(entries, key=lambda e: e.clip_id), duplicates


def _assemble(out: Path, takes: int, problems: list[dict], job: Job, filters: FilterConfig, config: BuildConfig,
              splits: dict[str, str], split_info: dict, results: list[TakeResult],
              time_limit_s: float | None) -> BuildReport:
    cache, robot = StageCache(job.cache_root), load_g1()
    rows, keep, dropped, contacts, frames = [], [], {}, [], []
    entries, duplicates = unique_clips(results)
    for entry in entries:  # decisions from the small statistics rows first ...
        raw = json.loads((cache.path("segment", entry.keys["segment"]) / f"{entry.clip_id}.json").read_text())
        record = ClipRecord.from_dict(raw, entry.clip_id)
        stats = read_row(cache.path("statistics", entry.keys["statistics"]))
        row = {"clip_id": record.clip_id, "speaker": record.speaker, "split": splits[record.take],
               "motion_seconds": (record.end_frame - record.start_frame) / job.segment.fps,
               "audio_seconds": stats.pop("audio_seconds")} | stats
        rows.append(row)
        decision = decide(row, filters)
        if decision.keep:
            retargeted = json.loads((cache.path("retarget", entry.keys["retarget"]) / REPORT_FILE).read_text())
            contacts.append(retargeted["retarget_report"]["contacts"])
            frames.append(retargeted["retarget_report"]["frames"])
            # a motion-only clip's source record and audio flag join its provenance
            keep.append((entry, record, stats, {key: raw[key] for key in ("source", "audio") if key in raw}))
        else:
            dropped[record.clip_id] = decision.failed_filters

    keep.sort(key=lambda kept: (splits[kept[1].take], kept[1].clip_id))  # the shards' order: split, clip id

    def kept_clips():  # ... then the kept clips' audio and motion, streamed into the shards in that order
        for entry, record, stats, source in keep:
            motion, frames, contacts = load_retargeted(cache.path("retarget", entry.keys["retarget"]))
            yield DatasetClip(
                clip_id=record.clip_id, speaker=record.speaker, take=record.take, emotion=record.emotion,
                split=splits[record.take], start_frame=record.start_frame, end_frame=record.end_frame,
                transcript=record.transcript, words=record.words,
                audio=load_audio(cache.path("segment", entry.keys["segment"]) / f"{entry.clip_id}.wav"),
                frames39=frames, qpos=motion.qpos, filter_stats=stats,
                provenance={f"{name}_key": key for name, key in entry.keys.items()} | {"code_version": __version__}
                | source,
                fps=motion.fps, foot_contacts=contacts)

    quarantined = [q.to_dict() for r in results for q in r.quarantined] + [q.to_dict() for q in duplicates] + problems
    out.mkdir(parents=True, exist_ok=True)
    shards = write_shards(kept_clips(), out, target_bytes=config.shard_bytes, presorted=True)
    stage_configs = {"build": asdict(config), "source": job.source.describe(), "segment": asdict(job.segment),
                     "retarget": asdict(job.retarget), "filters": filters.to_dict()}
    manifest = build_manifest(out, shards, dataset_version=config.dataset_version, code_version=__version__,
                              robot_asset_sha256=robot.asset.sha256, body_model_sha256=job.body_model_sha256,
                              stage_configs=stage_configs, split=split_info, stages=job.identities)
    write_manifest(out, manifest)
    seconds = {row["clip_id"]: row["motion_seconds"] for row in rows}
    drops = filter_drops(dropped, seconds, list(filters.filter_names))
    write_card(out, manifest, CardInputs(drops=drops, clips_considered=len(rows)))
    if rows:
        StatisticsTable.from_rows(rows, filters, robot.asset.sha256).write_parquet(out / "statistics.parquet")
    tallies = {name: StageTally() for name in STAGE_NAMES}
    for result in results:
        for name, tally in result.tallies.items():
            tallies[name].add(tally)
    report = BuildReport(out=out, takes=takes, clips=len(rows), kept=len(keep),
                         ran={name: t.ran for name, t in tallies.items() if t.ran},
                         cached={name: t.cached for name, t in tallies.items()},
                         quarantined=tuple(quarantined), split=split_info, dropped=dropped,
                         contacts=contact_summary(contacts, frames) if keep else {},
                         stages={name: {k: round(v, 3) if isinstance(v, float) else v for k, v in asdict(t).items()}
                                 for name, t in tallies.items()})
    with atomic_path(out / "run_report.json") as tmp:
        tmp.write_text(json.dumps({
            "takes": report.takes, "clips": report.clips, "kept": report.kept, "ran": report.ran,
            "cached": report.cached, "stages": report.stages, "quarantined": quarantined, "split": split_info,
            "dropped_by_filters": {k: list(v) for k, v in dropped.items()}, "contacts": report.contacts,
            "dropped_words": {r.take: list(r.dropped) for r in results}, "time_limit_s": time_limit_s},
            indent=1, sort_keys=True) + "\n")
    return report
