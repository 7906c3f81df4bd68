"""The stage graph behind ``beat2g1 build``: cached stages, executors, assembly into shards and manifest (from
BEAT2, or from a folder of SMPL-X parameter files)."""

from beat2g1.pipeline.build import BuildConfig, BuildReport, SplitConfig, build, build_motions, dry_run, dry_run_motions
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.pipeline.executors import EXECUTORS, Executor, LocalPool, RayCluster, make_executor
from beat2g1.pipeline.motions import SILENT_AUDIO, ClipTooShortError, MotionsConfig, discover_motions
from beat2g1.pipeline.stages import STAGES, Job, Stage, make_job, run_motion, run_take, walk

__all__ = ["EXECUTORS", "SILENT_AUDIO", "STAGES", "BuildConfig", "BuildReport", "ClipTooShortError", "Executor",
           "Job", "LocalPool", "MotionsConfig", "RayCluster", "SplitConfig", "Stage", "StageCache", "build",
           "build_motions", "discover_motions", "dry_run", "dry_run_motions", "make_executor", "make_job",
           "run_motion", "run_take", "stage_key", "walk"]
