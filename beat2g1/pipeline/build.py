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
from beat2g1.pipeline.executors import EXECUTORS
from beat2g1.pipeline.motions import (
    SILENT_AUDIO,
    MotionsConfig,
    MotionsCorpus,
    discover_motions,
    motion_segment_key,
    read_motion_splits,
    run_motion,
)
from beat2g1.pipeline.stages import STAGES, Job, TakeResult, load_retargeted, run_take, take_hashes
from beat2g1.retarget import preset
from beat2g1.retarget.report import contact_summary
from beat2g1.robot import load_g1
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


def _job(config: BuildConfig, cache: Path, body_model: str,
         motions: MotionsConfig | None = None) -> tuple[Job, FilterConfig]:
    filters = load_config(config.filters_config)
    return Job(cache_root=str(cache), segment=config.segment, retarget=preset(config.retarget_preset),
               filters=filters, body_model=str(Path(body_model).resolve()),
               body_model_sha256=file_sha256(body_model), motions=motions), filters


def dry_run(beat2: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
            config: BuildConfig = BuildConfig()) -> list[str]:
    """Lines saying, per stage, what a build would run and why (no cache entry for its key) or reuse."""
    corpus = discover(beat2)
    job, _ = _job(config, Path(out) / "cache", body_model)
    return _plan(job, [(str(files.take_id), job.segment_key(take_hashes(files)), "its files + segment config")
                       for files in corpus.takes])


def dry_run_motions(motions: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str,
                    config: BuildConfig = BuildConfig(), source: MotionsConfig = MotionsConfig()) -> list[str]:
    """:func:`dry_run` for a folder of SMPL-X parameter files (:func:`build_motions`)."""
    corpus = discover_motions(motions)
    job, _ = _job(config, Path(out) / "cache", body_model, source)
    return _plan(job, [(f.take, motion_segment_key(job, f), "its file + loader flags + window config")
                       for f in corpus.files])


def _plan(job: Job, segments: list[tuple[str, str, str]]) -> list[str]:
    """Dry-run lines for ``(take, segment key, what the key covers)`` of every take."""
    cache = StageCache(job.cache_root)
    counts: Counter = Counter()
    lines = []
    for take, segment_key, covers in segments:
        if not cache.has("segment", segment_key):
            counts["segment run"] += 1
            lines.append(f"segment    {take}: run (no entry for {covers} "
                         f"{segment_key[:12]}); its clips' retarget and statistics stages run after it")
            continue
        counts["segment cached"] += 1
        index = json.loads((cache.path("segment", segment_key) / "take.json").read_text())
        for clip_id in index["clips"]:
            retarget_key = job.retarget_key(segment_key, clip_id)
            for stage, key in (("retarget", retarget_key), ("statistics", job.statistics_key(retarget_key))):
                state = "cached" if cache.has(stage, key) else "run"
                counts[f"{stage} {state}"] += 1
                if state == "run":
                    lines.append(f"{stage:10s} {clip_id}: run (no entry for key {key[:12]}: its input or "
                                 f"{stage} config changed, or it never ran)")
    lines.append("summary: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) +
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
    results = _run(corpus.takes, job, run_take, workers, executor, address, progress)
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
    results = _run(corpus.files, job, run_motion, workers, executor, address, progress)
    problems = [{"stage": "discover", "item": str(p.path), "error_type": type(p).__name__, "message": str(p)}
                for p in corpus.problems]
    return _assemble(out, len(corpus.files), problems, job, filters, config, splits, split_info, results)


def _run(items, job: Job, task, workers: int | None, executor: str, address: str | None,
         progress: bool) -> list[TakeResult]:
    """``task(item, job)`` for every take on the executor, with progress bars; results sorted by take."""
    from rich.progress import Progress

    workers = workers or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()) or 1
    results: list[TakeResult] = []
    run = EXECUTORS[executor]
    stream = run(items, job, workers, task=task) if executor == "local" else run(items, job, address, task=task)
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


def _assemble(out: Path, takes: int, problems: list[dict], job: Job, filters: FilterConfig, config: BuildConfig,
              splits: dict[str, str], split_info: dict, results: list[TakeResult]) -> BuildReport:
    cache, robot = StageCache(job.cache_root), load_g1()
    rows, keep, dropped, contacts, frames = [], [], {}, [], []
    entries = sorted((e for r in results for e in r.clips), key=lambda e: e.clip_id)
    for entry in entries:  # decisions from the small statistics rows first ...
        raw = json.loads((cache.path("segment", entry.segment_key) / f"{entry.clip_id}.json").read_text())
        record = ClipRecord.from_dict(raw, entry.clip_id)
        stats = json.loads((cache.path("statistics", entry.statistics_key) / "row.json").read_text())
        row = {"clip_id": record.clip_id, "speaker": record.speaker, "split": splits[record.take],
               "motion_seconds": (record.end_frame - record.start_frame) / job.segment.fps,
               "audio_seconds": stats.pop("audio_seconds")} | stats
        rows.append(row)
        decision = decide(row, filters)
        if decision.keep:
            retargeted = json.loads((cache.path("retarget", entry.retarget_key) / "report.json").read_text())
            contacts.append(retargeted["contacts"])
            frames.append(retargeted["frames"])  # a motion-only clip's source record and audio flag join its provenance
            keep.append((entry, record, stats, {key: raw[key] for key in ("source", "audio") if key in raw}))
        else:
            dropped[record.clip_id] = decision.failed_filters

    def kept_clips():  # ... then the kept clips' audio and motion, streamed into the shards in clip-id order
        for entry, record, stats, source in keep:
            motion, frames, contacts = load_retargeted(cache, entry.retarget_key)
            yield DatasetClip(
                clip_id=record.clip_id, speaker=record.speaker, take=record.take, emotion=record.emotion,
                split=splits[record.take], start_frame=record.start_frame, end_frame=record.end_frame,
                transcript=record.transcript, words=record.words,
                audio=load_audio(cache.path("segment", entry.segment_key) / f"{entry.clip_id}.wav"),
                frames39=frames, qpos=motion.qpos, filter_stats=stats,
                provenance={"segment_key": entry.segment_key, "retarget_key": entry.retarget_key,
                            "statistics_key": entry.statistics_key, "code_version": __version__} | source,
                fps=motion.fps, foot_contacts=contacts)

    quarantined = [asdict(q) for r in results for q in r.quarantined] + problems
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
    ran = Counter()
    for result in results:
        ran.update(result.ran)
    segmented = sum(not any(q.stage == "segment" for q in r.quarantined) for r in results)
    total = {"segment": segmented, "retarget": len(rows), "statistics": len(rows)}
    report = BuildReport(out=out, takes=takes, clips=len(rows), kept=len(keep), ran=dict(ran),
                         cached={s: max(0, total[s] - ran.get(s, 0)) for s in STAGES},
                         quarantined=tuple(quarantined), split=split_info, dropped=dropped,
                         contacts=contact_summary(contacts, frames) if keep else {})
    with atomic_path(out / "run_report.json") as tmp:
        tmp.write_text(json.dumps({
            "takes": report.takes, "clips": report.clips, "kept": report.kept, "ran": report.ran,
            "cached": report.cached, "quarantined": quarantined, "split": split_info,
            "dropped_by_filters": {k: list(v) for k, v in dropped.items()}, "contacts": report.contacts,
            "dropped_words": {r.take: list(r.dropped) for r in results}}, indent=1, sort_keys=True) + "\n")
    return report
