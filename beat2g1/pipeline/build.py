"""``beat2g1 build``: BEAT2 (or the sample) in, a versioned, sharded robot-space dataset out.

discover -> [segment -> retarget (SMPL-X FK, IK, canonicalise, 39-D encode) -> statistics] per take on an
executor, each stage cached by content (:mod:`beat2g1.pipeline.stages`) -> decide -> split -> shards ->
manifest, and ``statistics.parquet`` of every clip (kept and dropped) for ``beat2g1 ablate``.  A failed
take or clip is quarantined in ``run_report.json`` with its stage, error type and message; the run goes
on.  Everything after the cached stages is a deterministic function of the cache entries and the
configuration, so a killed and resumed build writes the same bytes as an uninterrupted one.

:func:`build_motions` does the same for a folder of SMPL-X parameter files (``beat2g1 build --motions``): each
file is cut into equal windows with a flagged silent audio track (:mod:`beat2g1.pipeline.motions`), then
retargeted, filtered and written exactly like BEAT2 clips.
"""

from __future__ import annotations

import functools
import json
import os
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from beat2g1 import __version__
from beat2g1.atomic import atomic_path
from beat2g1.beat2 import Beat2Corpus, discover, load_audio
from beat2g1.clip_files import ClipRecord
from beat2g1.dataset import DatasetClip, build_manifest, write_manifest, write_shards
from beat2g1.hashing import file_sha256
from beat2g1.pipeline.cache import StageCache
from beat2g1.pipeline.clip_rows import read_row
from beat2g1.pipeline.executors import make_executor
from beat2g1.pipeline.motions import SILENT_AUDIO, MotionsConfig, MotionsCorpus, discover_motions, read_motion_splits
from beat2g1.pipeline.retargeting import REPORT_FILE, load_retargeted
from beat2g1.pipeline.stages import STAGES, ClipEntry, Job, StageTally, TakeResult, make_job, run_motion, run_take
from beat2g1.quarantine import Quarantined
from beat2g1.retarget import preset
from beat2g1.retarget.report import contact_summary
from beat2g1.robot import load_g1, resolve_g1_asset
from beat2g1.segment import SegmentConfig
from filters import FilterConfig, StatisticsTable, decide, load_config

BUILD_CONFIG_VERSION = 1


@dataclass(frozen=True)
class SplitConfig:
    """Train/validation split (version 1).

    ``method = "speakers"``: speaker-held-out, the paper's protocol: ``held_out`` speakers (default: the
    ``num_held_out`` with the highest speaker ids) form ``val``, all others ``train``.
    ``method = "csv"``: BEAT2's ``train_test_split.csv`` type of each take (train/val/test/additional).
    """

    version: int = 1
    method: str = "speakers"
    held_out: tuple[str, ...] = ()
    num_held_out: int = 3

    def assign(self, corpus: Beat2Corpus) -> tuple[dict[str, str], dict]:
        """``{take id: split}`` and the description recorded in the manifest."""
        if self.method == "csv":
            return {str(t.take_id): t.split or "unlisted" for t in corpus.takes}, {"method": "csv"}
        if self.method != "speakers":
            raise ValueError(f"split.method: expected 'speakers' or 'csv', got {self.method!r}")
        speakers = sorted({t.take_id.speaker for t in corpus.takes}, key=lambda s: (int(s.split("_")[0]), s))
        held_out = tuple(self.held_out) or tuple(speakers[-self.num_held_out:])
        unknown = sorted(set(held_out) - set(speakers))
        if unknown:
            raise ValueError(f"split.held_out: speaker {unknown[0]!r} is not in the corpus ({', '.join(speakers)})")
        splits = {str(t.take_id): "val" if t.take_id.speaker in held_out else "train" for t in corpus.takes}
        return splits, {"method": "speakers", "val_speakers": list(held_out),
                        "train_speakers": [s for s in speakers if s not in held_out]}

    def assign_motions(self, corpus: MotionsCorpus) -> tuple[dict[str, str], dict]:
        """``{take id: split}`` for parameter files and the manifest's description (rules in
        :mod:`beat2g1.pipeline.motions`: default held-out speakers are the last ``num_held_out`` by name, never all;
        ``csv`` reads ``train_test_split.csv`` of the folder)."""
        if self.method == "csv":
            listed = read_motion_splits(corpus.root)
            return {f.take: listed.get(f.take, "unlisted") for f in corpus.files}, {"method": "csv"}
        if self.method != "speakers":
            raise ValueError(f"split.method: expected 'speakers' or 'csv', got {self.method!r}")
        speakers = sorted({f.speaker for f in corpus.files})
        count = min(self.num_held_out, len(speakers) - 1) if len(speakers) > 1 else 0
        held_out = tuple(self.held_out) or tuple(speakers[len(speakers) - count:])
        unknown = sorted(set(held_out) - set(speakers))
        if unknown:
            raise ValueError(f"split.held_out: speaker {unknown[0]!r} is not in the folder ({', '.join(speakers)})")
        info = {"method": "speakers", "val_speakers": list(held_out),
                "train_speakers": [s for s in speakers if s not in held_out]}
        if not held_out:
            info["note"] = (f"one speaker ({', '.join(speakers)}): nothing is held out, every clip is train; put "
                            "each subject's files in its own folder, or use --split csv")
        return {f.take: "val" if f.speaker in held_out else "train" for f in corpus.files}, info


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
    stages: dict[str, dict] = field(default_factory=dict)  # stage -> ran, cached, failed, seconds (run_report.json)


def _job(config: BuildConfig, cache: Path, body_model: str,
         motions: MotionsConfig | None = None) -> tuple[Job, FilterConfig]:
    filters = load_config(config.filters_config)
    return make_job(cache_root=str(cache), segment=config.segment, retarget=preset(config.retarget_preset),
                    filters=filters, body_model=str(Path(body_model).resolve()),
                    body_model_sha256=file_sha256(body_model), robot_asset_sha256=resolve_g1_asset().sha256,
                    motions=motions), filters


def dry_run(beat2: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
            config: BuildConfig = BuildConfig()) -> list[str]:
    """Lines saying, per stage, what a build would run and why (no cache entry for its key) or reuse."""
    corpus = discover(beat2)
    job, _ = _job(config, Path(out) / "cache", body_model)
    return _plan(job, [run_take(files, job, dry=True) for files in corpus.takes])


def dry_run_motions(motions: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
                    config: BuildConfig = BuildConfig(), source: MotionsConfig = MotionsConfig()) -> list[str]:
    """:func:`dry_run` for a folder of SMPL-X parameter files (:func:`build_motions`)."""
    corpus = discover_motions(motions)
    job, _ = _job(config, Path(out) / "cache", body_model, source)
    return _plan(job, [run_motion(file, job, dry=True) for file in corpus.files])


def _plan(job: Job, walked: list[TakeResult]) -> list[str]:
    """Dry-run lines of the takes' dry walks: one per entry to compute, then a summary of the counts."""
    covers = {stage.name: stage.covers for stage in job.stages}
    lines = []
    for result in walked:
        for step in result.steps:
            after = "; its clips' later stages run after it" if step.stage == STAGES[0] else ""
            lines.append(f"{step.stage:10s} {step.item}: run (no entry for key {step.key[:12]} of its code, "
                         f"config and {covers[step.stage]}: one of them changed, or it never ran){after}")
    counts: Counter = Counter()
    for result in walked:
        for name, tally in result.tallies.items():
            counts[f"{name} cached"] += tally.cached
        counts.update(f"{step.stage} run" for step in result.steps)
    lines.append("summary: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()) if v) +
                 "; decide, split, shards and manifest always run (they read the cache)")
    return lines


def build(beat2: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
          config: BuildConfig = BuildConfig(), workers: int | None = None, executor: str = "local",
          address: str | None = None, progress: bool = True) -> BuildReport:
    """Build the dataset into ``out`` (cache in ``out/cache``); see the module docstring."""
    out = Path(out)
    corpus = discover(beat2)
    job, filters = _job(config, out / "cache", body_model)
    splits, split_info = config.split.assign(corpus)
    results = _run(corpus.takes, functools.partial(run_take, job=job), workers, executor, address, progress)
    problems = [{"stage": "discover", "item": str(p.path), "error_type": type(p).__name__, "message": str(p)}
                for p in corpus.problems]
    return _assemble(out, len(corpus.takes), problems, job, filters, config, splits, split_info, results)


def build_motions(motions: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
                  config: BuildConfig = BuildConfig(), source: MotionsConfig = MotionsConfig(),
                  workers: int | None = None, executor: str = "local", address: str | None = None,
                  progress: bool = True) -> BuildReport:
    """Build the dataset from a folder of SMPL-X parameter files (:mod:`beat2g1.pipeline.motions`: one take per
    file, equal windows, a flagged silent audio track; speakers from the folders); otherwise as :func:`build`.
    The manifest's ``stage_configs.motions`` records ``source`` and the audio placeholder."""
    out = Path(out)
    corpus = discover_motions(motions)
    job, filters = _job(config, out / "cache", body_model, source)
    splits, split_info = config.split.assign_motions(corpus)
    results = _run(corpus.files, functools.partial(run_motion, job=job), workers, executor, address, progress)
    problems = [{"stage": "discover", "item": str(p.path), "error_type": type(p).__name__, "message": str(p)}
                for p in corpus.problems]
    return _assemble(out, len(corpus.files), problems, job, filters, config, splits, split_info, results)


def _run(items, task, workers: int | None, executor: str, address: str | None,
         progress: bool) -> list[TakeResult]:
    """``task(item)`` for every take on the executor, with progress bars; results sorted by take."""
    from rich.progress import Progress

    workers = workers or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()) or 1
    results: list[TakeResult] = []
    stream = make_executor(executor, workers, address).map(task, items)
    with Progress(disable=not progress) as bar:
        tasks = {stage: bar.add_task(stage, total=len(items) if stage == "segment" else 0)
                 for stage in STAGES}
        for result in stream:
            results.append(result)
            bar.advance(tasks["segment"])
            for stage in STAGES[1:]:
                bar.update(tasks[stage], total=bar.tasks[tasks[stage]].total + len(result.clips),
                           advance=len(result.clips))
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
              splits: dict[str, str], split_info: dict, results: list[TakeResult]) -> BuildReport:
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

    def kept_clips():  # ... then the kept clips' audio and motion, streamed into the shards in clip-id order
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
    stage_configs = {"build": asdict(config), "segment": asdict(job.segment), "retarget": asdict(job.retarget),
                     "filters": filters.to_dict()}
    if job.motions is not None:
        stage_configs["motions"] = asdict(job.motions) | {"audio": SILENT_AUDIO}
    manifest = build_manifest(out, shards, dataset_version=config.dataset_version, code_version=__version__,
                              robot_asset_sha256=robot.asset.sha256, body_model_sha256=job.body_model_sha256,
                              stage_configs=stage_configs, split=split_info)
    write_manifest(out, manifest)
    if rows:
        StatisticsTable.from_rows(rows, filters, robot.asset.sha256).write_parquet(out / "statistics.parquet")
    tallies = {name: StageTally() for name in STAGES}
    for result in results:
        for name, tally in result.tallies.items():
            tallies[name].add(tally)
    report = BuildReport(out=out, takes=takes, clips=len(rows), kept=len(keep),
                         ran={name: t.ran for name, t in tallies.items() if t.ran},
                         cached={name: t.cached for name, t in tallies.items()},
                         quarantined=tuple(quarantined), split=split_info, dropped=dropped,
                         contacts=contact_summary(contacts, frames) if keep else {},
                         stages={name: asdict(t) | {"seconds": round(t.seconds, 3)} for name, t in tallies.items()})
    with atomic_path(out / "run_report.json") as tmp:
        tmp.write_text(json.dumps({
            "takes": report.takes, "clips": report.clips, "kept": report.kept, "ran": report.ran,
            "cached": report.cached, "stages": report.stages, "quarantined": quarantined, "split": split_info,
            "dropped_by_filters": {k: list(v) for k, v in dropped.items()}, "contacts": report.contacts,
            "dropped_words": {r.take: list(r.dropped) for r in results}}, indent=1, sort_keys=True) + "\n")
    return report
