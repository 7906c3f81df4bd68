"""The stage graph behind ``beat2g1 build``: cached stages, executors, assembly into shards and manifest."""

from beat2g1.pipeline.build import BuildConfig, BuildReport, SplitConfig, build, dry_run
from beat2g1.pipeline.cache import StageCache, stage_key
from beat2g1.pipeline.stages import STAGES, Job, run_take

__all__ = ["STAGES", "BuildConfig", "BuildReport", "Job", "SplitConfig", "StageCache", "build", "dry_run",
           "run_take", "stage_key"]
