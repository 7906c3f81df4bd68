"""The cached per-take stages of ``beat2g1 build``, declared once as data and walked by one function.

========== ===== ====================================================== =======================================
stage      per   computes (cached output)                               key inputs (besides code and config)
========== ===== ====================================================== =======================================
segment    take  read the take + pause segmentation (clip npz/wav/json)  its files' sha256, take id, split
retarget   clip  SMPL-X FK -> targets -> mink IK -> canonicalise -> 39-D segment key, clip id, body model, robot
statistics clip  every quality filter's statistics (row.json)            retarget key
========== ===== ====================================================== =======================================

A :class:`Stage` names the stage, the function that fills its entry, the inputs and configuration of its key and the
modules whose code computes it. Every key is :func:`~beat2g1.pipeline.cache.stage_key` of the stage name, its **code
fingerprint**, its configuration and its inputs, so changing a stage's code or configuration re-runs that stage and
the ones after it (their keys hold its key), nothing before. The fingerprint of a stage is
:func:`~beat2g1.fingerprint.code_fingerprint` of its ``code`` modules (their source and every first-party
module they import); the statistics stage's is its own module's source plus :func:`filters.statistics_fingerprint`
(the registered filters' statistics code, their thresholds left out: a threshold never re-runs statistics) -- what
it imports from the retarget stage is covered by the retarget key. There is no version to bump. A stage's ``code``
module holds everything that shapes its output; this module only wires them (an edit here changes no entry). A
stage's module never imports a later stage's module, so editing the retargeter does not re-segment and editing a
filter does not re-retarget.

For a folder of SMPL-X parameter files (``beat2g1 build --motions``) the segment stage is :data:`MOTIONS_SEGMENT`
(:mod:`beat2g1.pipeline.motions`: load, resample, cut into equal windows, silent audio); the retarget and statistics
stages are the same.  :func:`walk` runs one take through its stages, or with ``dry=True`` only looks each key up;
``beat2g1 build`` and ``beat2g1 build --dry-run`` both use it.  SMPL-X kinematics, retargeting, canonicalisation and
encoding share one cached stage because their intermediate results (55 joint frames per motion frame) are far
larger than the qpos they produce and cheap to recompute.  Decisions, the split, the shards and the manifest are
computed by the build from these entries.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

from beat2g1.beat2 import TakeFiles
from beat2g1.fingerprint import code_fingerprint
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.pipeline.clip_rows import statistics_entry
from beat2g1.pipeline.motions import MotionFile, MotionsConfig, motion_segment_inputs, segment_motion_file
from beat2g1.pipeline.retargeting import retarget_entry, worker_retargeter
from beat2g1.pipeline.takes import read_take_index, segment_beat2_take, segment_inputs
from beat2g1.quarantine import ITEM_ERRORS, Quarantined
from beat2g1.retarget import RetargetConfig
from beat2g1.segment import SegmentConfig
from filters import FilterConfig, statistics_fingerprint


@dataclass(frozen=True)
class Job:
    """What every take is processed with (picklable: sent to process-pool and Ray workers).

    ``fingerprints`` (stage name -> code fingerprint) is computed once by :func:`make_job` in the driver, so every
    worker keys its entries with the same code identity.
    """

    cache_root: str
    segment: SegmentConfig
    retarget: RetargetConfig
    filters: FilterConfig
    body_model: str
    body_model_sha256: str
    robot_asset_sha256: str
    fingerprints: Mapping[str, str]
    motions: MotionsConfig | None = None  # loader flags of a `--motions` build; None for BEAT2

    @property
    def stages(self) -> tuple[Stage, ...]:
        """The stages of this job's source, in order."""
        return MOTIONS_STAGES if self.motions is not None else BEAT2_STAGES

    def key(self, stage: Stage, item: object, keys: Mapping[str, str]) -> str:
        """Cache key of ``stage`` for ``item`` (a take's files, a parameter file, or a clip id), given the keys of
        the earlier stages (``keys``)."""
        return stage_key(stage.name, self.fingerprints[stage.name], stage.config(self), *stage.inputs(self, item, keys))


@dataclass(frozen=True)
class Stage:
    """One cached stage.

    Attributes:
        name: entries live under ``cache/<name>/``; the quarantine records' ``stage``.
        per: ``"take"`` (one entry per take or parameter file) or ``"clip"`` (one per clip of a segment entry).
        covers: what the key holds besides the code and the configuration (dry-run lines, docs).
        code: modules whose code computes the entry (fingerprinted with the first-party modules they import).
        config: ``config(job)``: the JSON-able configuration in the key.
        inputs: ``inputs(job, item, keys)``: content hashes / earlier keys the output depends on.
        compute: ``compute(job, item, entries, folder)``: fill ``folder``, the new entry, given the earlier stages'
            entry folders ``entries``; returns a :class:`Quarantined` for a per-item failure it caught itself, else
            None (per-item errors it raises are quarantined by :func:`walk`).
        extra_code: a further fingerprint of code found at run time (the registered filters), or None.
        closure: whether ``code`` is fingerprinted with the modules it imports (else alone: when the earlier
            stages' keys and ``extra_code`` already cover what it imports).
    """

    name: str
    per: str
    covers: str
    code: tuple[str, ...]
    config: Callable[[Job], object]
    inputs: Callable[[Job, object, Mapping[str, str]], tuple[str, ...]]
    compute: Callable[[Job, object, Mapping[str, Path], Path], Quarantined | None]
    extra_code: Callable[[], str] | None = None
    closure: bool = True

    def fingerprint(self) -> str:
        """The stage's code fingerprint (see the module docstring)."""
        code = code_fingerprint(*self.code, closure=self.closure)
        return code if self.extra_code is None else f"{code}+{self.extra_code()}"


def _segment_beat2(job: Job, files: TakeFiles, entries: Mapping[str, Path], folder: Path) -> None:
    segment_beat2_take(files, job.segment, folder)


def _segment_motions(job: Job, file: MotionFile, entries: Mapping[str, Path], folder: Path) -> None:
    body_model = worker_retargeter(job.body_model, job.retarget).body_model  # the one the retargeter uses
    segment_motion_file(file, job.motions, job.segment, body_model, folder)


def _retarget(job: Job, clip_id: str, entries: Mapping[str, Path], folder: Path) -> Quarantined | None:
    return retarget_entry(worker_retargeter(job.body_model, job.retarget), entries["segment"], clip_id, folder)


def _statistics(job: Job, clip_id: str, entries: Mapping[str, Path], folder: Path) -> None:
    statistics_entry(job.filters, entries["segment"], clip_id, entries["retarget"], folder)


BEAT2_SEGMENT = Stage(
    "segment", "take", "the take's files, take id and split", ("beat2g1.pipeline.takes",),
    config=lambda job: asdict(job.segment), inputs=lambda job, files, keys: segment_inputs(files),
    compute=_segment_beat2)
MOTIONS_SEGMENT = Stage(
    "segment", "take", "the file, its take id, speaker and path, the body model", ("beat2g1.pipeline.motions",),
    config=lambda job: {"source": "smplx-params", "motions": asdict(job.motions), "segment": asdict(job.segment)},
    inputs=lambda job, file, keys: motion_segment_inputs(file, job.body_model_sha256), compute=_segment_motions)
RETARGET = Stage(
    "retarget", "clip", "the segment entry, clip id, body model and robot asset", ("beat2g1.pipeline.retargeting",),
    config=lambda job: asdict(job.retarget),
    inputs=lambda job, clip_id, keys: (keys["segment"], clip_id, job.body_model_sha256, job.robot_asset_sha256),
    compute=_retarget)
STATISTICS = Stage(
    "statistics", "clip", "the retarget entry", ("beat2g1.pipeline.clip_rows",),
    config=lambda job: job.filters.statistic_parameters(), inputs=lambda job, clip_id, keys: (keys["retarget"],),
    compute=_statistics, extra_code=statistics_fingerprint, closure=False)
BEAT2_STAGES = (BEAT2_SEGMENT, RETARGET, STATISTICS)
MOTIONS_STAGES = (MOTIONS_SEGMENT, RETARGET, STATISTICS)
#: Stage names in order (the same for both sources).
STAGES = tuple(stage.name for stage in BEAT2_STAGES)


def make_job(cache_root: str, segment: SegmentConfig, retarget: RetargetConfig, filters: FilterConfig,
             body_model: str, body_model_sha256: str, robot_asset_sha256: str,
             motions: MotionsConfig | None = None) -> Job:
    """A :class:`Job` with every stage's code fingerprint computed here, once."""
    stages = MOTIONS_STAGES if motions is not None else BEAT2_STAGES
    return Job(cache_root, segment, retarget, filters, body_model, body_model_sha256, robot_asset_sha256,
               {stage.name: stage.fingerprint() for stage in stages}, motions)


@dataclass(frozen=True)
class ClipEntry:
    """A clip that went through every stage: its id and its entries' keys (stage name -> key, in stage order)."""

    clip_id: str
    keys: Mapping[str, str]


@dataclass(frozen=True)
class Step:
    """A stage whose entry was missing for ``item``: it ran (or, in a dry run, would run)."""

    stage: str
    item: str
    key: str


@dataclass
class StageTally:
    """Per stage and take: entries computed, found cached, failed (quarantined) and the seconds spent computing."""

    ran: int = 0
    cached: int = 0
    failed: int = 0
    seconds: float = 0.0

    def add(self, other: StageTally) -> None:
        self.ran, self.cached = self.ran + other.ran, self.cached + other.cached
        self.failed, self.seconds = self.failed + other.failed, self.seconds + other.seconds


@dataclass(frozen=True)
class TakeResult:
    take: str
    speaker: str
    clips: tuple[ClipEntry, ...] = ()
    quarantined: tuple[Quarantined, ...] = ()
    tallies: Mapping[str, StageTally] = field(default_factory=dict)
    steps: tuple[Step, ...] = ()  # the entries that were missing (computed, or in a dry run to compute)
    dropped: tuple[dict, ...] = ()  # word runs segmentation could not turn into clips

    @property
    def ran(self) -> dict[str, int]:
        """stage -> entries computed (not found in the cache); stages that computed none are left out."""
        return {name: tally.ran for name, tally in self.tallies.items() if tally.ran}


def walk(job: Job, item: object, take: str, speaker: str, dry: bool = False) -> TakeResult:
    """Run (or find in the cache) every stage of :attr:`Job.stages` for one take or parameter file ``item``;
    per-item failures (:data:`~beat2g1.quarantine.ITEM_ERRORS`) are quarantined, never raised.  With ``dry=True``
    nothing is computed: the result's ``steps`` are the entries a build would compute (a missing segment entry
    hides its clips, which are then unknown)."""
    cache, stages = StageCache(job.cache_root), job.stages
    tallies = {stage.name: StageTally() for stage in stages}
    steps: list[Step] = []

    def visit(stage: Stage, name: str, subject: object, keys: dict[str, str], entries: dict[str, Path]) -> bool:
        """Key ``stage`` for ``subject`` into ``keys``/``entries``; compute it if missing.  Returns whether the
        entry exists now; a failure it returns is raised as :class:`_Failed`, one it raises propagates."""
        tally = tallies[stage.name]
        keys[stage.name] = key = job.key(stage, subject, keys)
        entries[stage.name] = cache.path(stage.name, key)
        if cache.has(stage.name, key):
            tally.cached += 1
            return True
        steps.append(Step(stage.name, name, key))
        if dry:
            return False
        start = time.perf_counter()
        try:
            with cache.writing(stage.name, key) as folder:
                failure = stage.compute(job, subject, entries, folder)
                if failure is not None:
                    raise _Failed(failure)
        finally:
            tally.seconds += time.perf_counter() - start
        tally.ran += 1
        return True

    def result(clips=(), quarantined=(), dropped=()) -> TakeResult:
        return TakeResult(take, speaker, tuple(clips), tuple(quarantined), tallies, tuple(steps), tuple(dropped))

    first, *later = stages
    keys: dict[str, str] = {}
    entries: dict[str, Path] = {}
    try:
        if not visit(first, take, item, keys, entries):
            return result()
    except (_Failed, *ITEM_ERRORS) as error:
        tallies[first.name].failed += 1
        return result(quarantined=[_quarantined(first.name, take, error)])
    index = read_take_index(entries[first.name])
    clips, quarantined = [], []
    for clip_id in index["clips"]:
        clip_keys, clip_entries, stage = dict(keys), dict(entries), later[0]
        try:
            for stage in later:
                visit(stage, clip_id, clip_id, clip_keys, clip_entries)
        except (_Failed, *ITEM_ERRORS) as error:
            tallies[stage.name].failed += 1
            quarantined.append(_quarantined(stage.name, clip_id, error))
            continue
        if not dry:
            clips.append(ClipEntry(clip_id, clip_keys))
    return result(clips, quarantined, index["dropped"])


class _Failed(Exception):
    """A failure a stage's compute caught and returned (carried out of the cache entry being written)."""

    def __init__(self, record: Quarantined):
        super().__init__(str(record))
        self.record = record


def _quarantined(stage: str, item: str, error: BaseException) -> Quarantined:
    return error.record if isinstance(error, _Failed) else Quarantined.of(stage, item, error)


def run_take(files: TakeFiles, job: Job, dry: bool = False) -> TakeResult:
    """:func:`walk` of one BEAT2 take."""
    return walk(job, files, str(files.take_id), files.take_id.speaker, dry)


def run_motion(file: MotionFile, job: Job, dry: bool = False) -> TakeResult:
    """:func:`walk` of one SMPL-X parameter file (:mod:`beat2g1.pipeline.motions`)."""
    return walk(job, file, file.take, file.speaker, dry)
