"""The stage graph behind ``beat2g1 build``: sources, cached stages, executors, assembly into shards and manifest.

A build reads one :class:`Source`: a BEAT2 tree (:class:`Beat2Source`) or a folder of SMPL-X parameter files
(:class:`MotionsSource`); a further source is one module with one class of the same members.
"""

from beat2g1.pipeline.beat2_source import Beat2Source
from beat2g1.pipeline.build import BuildConfig, BuildReport, SplitConfig, build, dry_run
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.pipeline.executors import EXECUTORS, Executor, LocalPool, RayCluster, make_executor
from beat2g1.pipeline.motions import SILENT_AUDIO, ClipTooShortError, MotionsConfig, MotionsSource, discover_motions
from beat2g1.pipeline.source import Discovery, Source, Take, speaker_order
from beat2g1.pipeline.stages import STAGE_NAMES, STAGES, Job, Stage, make_job, run_take, walk

__all__ = ["EXECUTORS", "SILENT_AUDIO", "STAGES", "STAGE_NAMES", "Beat2Source", "BuildConfig", "BuildReport",
           "ClipTooShortError", "Discovery", "Executor", "Job", "LocalPool", "MotionsConfig", "MotionsSource",
           "RayCluster", "Source", "SplitConfig", "Stage", "StageCache", "Take", "build", "discover_motions",
           "dry_run", "make_executor", "make_job", "run_take", "speaker_order", "stage_key", "walk"]
