"""The cached per-take stages of ``beat2g1 build``, declared once as data and walked by one function.

========== ===== ====================================================== =======================================
stage      per   computes (cached output)                               key inputs (besides identity and config)
========== ===== ====================================================== =======================================
segment    take  the source's first stage: one take -> its clips        the source's (e.g. files, take id, split)
retarget   clip  SMPL-X FK -> targets -> mink IK -> canonicalise -> 39-D segment key, clip id, body model
statistics clip  every quality filter's statistics (row.json)            retarget key
========== ===== ====================================================== =======================================

A :class:`Stage` names the stage, the function that fills its entry, the inputs and configuration of its key and the
code that computes it.  Every key is :func:`~beat2g1.pipeline.cache.stage_key` of the stage name, its **identity**,
its configuration and its inputs.  The identity (:meth:`Stage.identity`, recorded per stage in ``manifest.json``)
is everything a stage's output depends on besides its inputs and configuration:

* ``code``: the fingerprint of the toolkit's code that computes it (:class:`beat2g1.fingerprint.Code`, one
  normal form for every stage: comments and docstrings never re-run anything, a changed constant does): the
  source's :attr:`~beat2g1.pipeline.source.Source.code` for ``segment``, :mod:`beat2g1.pipeline.retargeting` and
  everything it imports for ``retarget``, :func:`filters.registry.statistics_code` (the registered filters'
  statistics, their thresholds left out) for ``statistics``;
* ``dependencies``: the installed version of every third-party distribution that code imports, and of what those
  require (:func:`beat2g1.dependencies.dependency_versions`: mink, mujoco, qpsolvers, daqp, numpy, scipy, ... for
  ``retarget``; pinocchio, python-fcl, trimesh, ... for ``statistics``);
* ``assets``: the sha256 of every file of the robot asset the stage reads (the MJCF and each mesh it references,
  :meth:`beat2g1.robot.RobotAsset.files`).

So changing a stage's code, a library under it, an asset or its configuration re-runs that stage and the ones after
it (their keys hold its key), nothing before; there is no version to bump.  A stage's module never imports a later
stage's module, so editing the retargeter does not re-segment and editing a filter does not re-retarget; this module
only wires them (an edit here changes no entry).

The first stage is the source's (:class:`beat2g1.pipeline.source.Source`): BEAT2's pause segmentation, or the
equal windows of an SMPL-X parameter file; the retarget and statistics stages are the same for every source.
:func:`walk` runs one take through its stages, or with ``dry=True`` only looks each key up; ``beat2g1 build`` and
``beat2g1 build --dry-run`` both use it.  SMPL-X kinematics, retargeting, canonicalisation and encoding share one
cached stage because their intermediate results (55 joint frames per motion frame) are far larger than the qpos they
produce and cheap to recompute.  Decisions, the split, the shards and the manifest are computed by the build from
these entries.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from beat2g1.dependencies import dependency_versions
from beat2g1.fingerprint import Code, code_of
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.pipeline.clip_rows import statistics_entry
from beat2g1.pipeline.retargeting import retarget_entry, worker_retargeter
from beat2g1.pipeline.source import Source, Take
from beat2g1.pipeline.takes import read_take_index
from beat2g1.quarantine import QUARANTINED, Quarantined, note_item
from beat2g1.retarget import RetargetConfig
from beat2g1.segment import SegmentConfig
from filters import FilterConfig, statistics_code


@dataclass(frozen=True)
class Job:
    """What every take is processed with (picklable: sent to process-pool and Ray workers; its paths absolute, since
    a Ray worker runs in the folder its node was started from).

    ``identities`` (stage name -> :meth:`Stage.identity`) are computed once by :func:`make_job` in the driver, so
    every worker keys its entries with the same code, dependency and asset identity.
    """

    cache_root: str
    source: Source
    segment: SegmentConfig
    retarget: RetargetConfig
    filters: FilterConfig
    body_model: str
    body_model_sha256: str
    robot_files: Mapping[str, str]  # the robot asset's files (MJCF and meshes) -> sha256
    identities: Mapping[str, Mapping] = field(default_factory=dict)

    def key(self, stage: Stage, item: object, keys: Mapping[str, str]) -> str:
        """Cache key of ``stage`` for ``item`` (a :class:`~beat2g1.pipeline.source.Take` or a clip id), given the
        keys of the earlier stages (``keys``)."""
        return stage_key(stage.name, self.identities[stage.name], stage.config(self), *stage.inputs(self, item, keys))

    def worker_body_model(self):
        """The build's SMPL-X body model, loaded once per process (the one the retargeter uses)."""
        return worker_retargeter(self.body_model, self.retarget).body_model


@dataclass(frozen=True, kw_only=True)
class Stage:
    """One cached stage.

    Attributes:
        name: entries live under ``cache/<name>/``; the quarantine records' ``stage``.
        per: ``"take"`` (one entry per take) or ``"clip"`` (one per clip of a segment entry).
        covers: ``covers(job)``: what the key holds besides identity and configuration (dry-run lines, docs).
        code: ``code(job)``: the :class:`~beat2g1.fingerprint.Code` that computes the entry.
        config: ``config(job)``: the JSON-able configuration in the key.
        inputs: ``inputs(job, item, keys)``: content hashes / earlier keys the output depends on.
        compute: ``compute(job, item, entries, folder)``: fill ``folder``, the new entry, given the earlier stages'
            entry folders ``entries``; returns a :class:`Quarantined` for a per-item failure it caught itself, else
            None (per-item errors it raises are quarantined by :func:`walk`).
        reads_robot: whether the stage reads the robot asset (its files' hashes join the identity).
    """

    name: str
    per: str
    covers: Callable[[Job], str]
    code: Callable[[Job], Code]
    config: Callable[[Job], object]
    inputs: Callable[[Job, object, Mapping[str, str]], tuple[str, ...]]
    compute: Callable[[Job, object, Mapping[str, Path], Path], Quarantined | None]
    reads_robot: bool = False

    def identity(self, job: Job) -> dict:
        """``{"code": fingerprint, "dependencies": {distribution: version}, "assets": {file: sha256}}`` (module
        docstring)."""
        code = self.code(job)
        return {"code": code.fingerprint, "dependencies": dependency_versions(code.packages),
                "assets": dict(job.robot_files) if self.reads_robot else {}}


def _segment(job: Job, take: Take, entries: Mapping[str, Path], folder: Path) -> None:
    job.source.segment(take, job.segment, folder, job.worker_body_model)


def _retarget(job: Job, clip_id: str, entries: Mapping[str, Path], folder: Path) -> Quarantined | None:
    return retarget_entry(worker_retargeter(job.body_model, job.retarget), entries["segment"], clip_id, folder)


def _statistics(job: Job, clip_id: str, entries: Mapping[str, Path], folder: Path) -> None:
    statistics_entry(job.filters, entries["segment"], clip_id, entries["retarget"], folder)


SEGMENT = Stage(
    name="segment", per="take", covers=lambda job: job.source.covers, code=lambda job: code_of(*job.source.code),
    config=lambda job: job.source.segment_config(job.segment),
    inputs=lambda job, take, keys: job.source.segment_inputs(take, job.body_model_sha256), compute=_segment)
RETARGET = Stage(
    name="retarget", per="clip", covers=lambda job: "the segment entry, clip id and body model",
    code=lambda job: code_of("beat2g1.pipeline.retargeting"), config=lambda job: asdict(job.retarget),
    inputs=lambda job, clip_id, keys: (keys["segment"], clip_id, job.body_model_sha256), compute=_retarget,
    reads_robot=True)
STATISTICS = Stage(
    name="statistics", per="clip", covers=lambda job: "the retarget entry",
    code=lambda job: code_of("beat2g1.pipeline.clip_rows", closure=False) | statistics_code(),
    config=lambda job: job.filters.statistic_parameters(), inputs=lambda job, clip_id, keys: (keys["retarget"],),
    compute=_statistics, reads_robot=True)
#: The stages in order (the same for every source: only the first stage's code and keys are the source's).
STAGES: tuple[Stage, ...] = (SEGMENT, RETARGET, STATISTICS)
#: Stage names in order.
STAGE_NAMES = tuple(stage.name for stage in STAGES)


def make_job(cache_root: str, source: Source, segment: SegmentConfig, retarget: RetargetConfig,
             filters: FilterConfig, body_model: str, body_model_sha256: str,
             robot_files: Mapping[str, str]) -> Job:
    """A :class:`Job` with every stage's identity computed here, once."""
    job = Job(cache_root, source, segment, retarget, filters, body_model, body_model_sha256, dict(robot_files))
    return replace(job, identities={stage.name: stage.identity(job) for stage in STAGES})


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
    """Per stage and take: entries computed, found cached, failed (quarantined), and the seconds spent computing
    them: wall-clock (``seconds``) and CPU of the computing process (``cpu_seconds``: on a loaded machine the
    cost a dedicated core would take)."""

    ran: int = 0
    cached: int = 0
    failed: int = 0
    seconds: float = 0.0
    cpu_seconds: float = 0.0

    def add(self, other: StageTally) -> None:
        self.ran, self.cached = self.ran + other.ran, self.cached + other.cached
        self.failed, self.seconds = self.failed + other.failed, self.seconds + other.seconds
        self.cpu_seconds += other.cpu_seconds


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


def walk(job: Job, take: Take, dry: bool = False) -> TakeResult:
    """Run (or find in the cache) every stage of :data:`STAGES` for one take.

    A per-item failure (:data:`~beat2g1.quarantine.QUARANTINED`: the toolkit's error family and the named numeric
    failures) is quarantined, never raised; any other exception is a bug and propagates, noted with the stage and
    the item (:func:`~beat2g1.quarantine.note_item`).  With ``dry=True`` nothing is computed: the result's ``steps``
    are the entries a build would compute (a missing segment entry hides its clips, which are then unknown).
    """
    cache = StageCache(job.cache_root)
    tallies = {stage.name: StageTally() for stage in STAGES}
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
        start, cpu = time.perf_counter(), time.process_time()
        try:
            with cache.writing(stage.name, key) as folder:
                failure = stage.compute(job, subject, entries, folder)
                if failure is not None:
                    raise _Failed(failure)
        except (_Failed, *QUARANTINED):
            raise
        except Exception as error:
            note_item(error, stage.name, name)
            raise
        finally:
            tally.seconds += time.perf_counter() - start
            tally.cpu_seconds += time.process_time() - cpu
        tally.ran += 1
        return True

    def result(clips=(), quarantined=(), dropped=()) -> TakeResult:
        return TakeResult(take.id, take.speaker, tuple(clips), tuple(quarantined), tallies, tuple(steps),
                          tuple(dropped))

    first, *later = STAGES
    keys: dict[str, str] = {}
    entries: dict[str, Path] = {}
    try:
        if not visit(first, take.id, take, keys, entries):
            return result()
    except (_Failed, *QUARANTINED) as error:
        tallies[first.name].failed += 1
        return result(quarantined=[_quarantined(first.name, take.id, error)])
    index = read_take_index(entries[first.name])
    clips, quarantined = [], []
    for clip_id in index["clips"]:
        clip_keys, clip_entries, stage = dict(keys), dict(entries), later[0]
        try:
            for stage in later:
                visit(stage, clip_id, clip_id, clip_keys, clip_entries)
        except (_Failed, *QUARANTINED) as error:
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


def run_take(take: Take, job: Job, dry: bool = False) -> TakeResult:
    """:func:`walk` with the job last (bound with :func:`functools.partial` for an executor)."""
    return walk(job, take, dry)
