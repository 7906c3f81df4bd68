"""``beat2g1 build``: the main job, a source through the cached stages into a sharded dataset, and its summary.

The source is named by one flag, each flag one entry of :data:`SOURCES` (the flag, its help, the shared-input check
and how the :class:`~beat2g1.pipeline.source.Source` is made from the arguments).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

from beat2g1.command import Command
from beat2g1.retarget.cli import PRESET_HELP, add_motion_flags, contact_table, motion_flags_only_with_motions


@dataclass(frozen=True, kw_only=True)
class SourceFlag:
    """How ``beat2g1 build`` takes one kind of source: ``--flag DIR``, its help, ``check(args)`` of the shared
    input (:mod:`beat2g1.inputs`), and ``make(args)`` the :class:`~beat2g1.pipeline.source.Source`."""

    flag: str
    help: str
    check: Callable[[argparse.Namespace], None]
    make: Callable[[argparse.Namespace], object]

    @property
    def dest(self) -> str:
        return self.flag.removeprefix("--").replace("-", "_")


def _check_beat2(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_beat2

    motion_flags_only_with_motions(args, "--beat2")
    check_beat2(args.beat2)


def _beat2(args: argparse.Namespace):
    from beat2g1.pipeline import Beat2Source

    return Beat2Source(args.beat2)


def _check_motions(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_motions

    check_motions(args.motions)


def _motions(args: argparse.Namespace):
    from beat2g1.pipeline import MotionsConfig, MotionsSource

    return MotionsSource(args.motions, MotionsConfig(up_axis=args.up_axis, fps=args.fps))


#: The sources ``beat2g1 build`` reads, one flag each (exactly one is given).
SOURCES = (
    SourceFlag(flag="--beat2", help="BEAT2 folder (beat_english_v2.0.0 or its parent)", check=_check_beat2,
               make=_beat2),
    SourceFlag(flag="--motions", help="folder of SMPL-X parameter files (.npy PHUMA, .npz AMASS / smplx / BEAT2); "
                                      "speaker = the file's folder below DIR, or 'motions'",
               check=_check_motions, make=_motions),
)


def _given(args: argparse.Namespace) -> SourceFlag:
    return next(source for source in SOURCES if getattr(args, source.dest) is not None)


def _arguments(parser: argparse.ArgumentParser) -> None:
    sources = parser.add_mutually_exclusive_group(required=True)
    for source in SOURCES:
        sources.add_argument(source.flag, default=None, metavar="DIR", help=source.help)
    add_motion_flags(parser)
    parser.add_argument("--out", required=True, help="dataset folder (the stage cache lives in OUT/cache)")
    parser.add_argument("--body-model", required=True, metavar="PATH", help="SMPL-X model file (or the stand-in)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    parser.add_argument("--executor", default="local",
                        help="where takes run, a name in beat2g1.pipeline.executors.EXECUTORS (default: %(default)s)")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: start a local instance)")
    from beat2g1.pipeline.executors import DEFAULT_TIME_LIMIT_S

    parser.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT_S, metavar="SECONDS",
                        help="a take running longer is stopped and quarantined, the run goes on (default: "
                             "%(default)g; 0: no limit)")
    parser.add_argument("--preset", default="default", help=PRESET_HELP)
    parser.add_argument("--filters", default=None, metavar="TOML", help="filter configuration")
    parser.add_argument("--split", choices=["speakers", "csv"], default="speakers",
                        help="speaker-held-out (default) or the source's train_test_split.csv (BEAT2's; for "
                             "--motions: DIR/train_test_split.csv, columns id,type with the file's take id)")
    parser.add_argument("--val-speakers", default=None, metavar="A,B,C",
                        help="held-out speakers, e.g. 2_scott,... (default: the last 3 in natural order)")
    parser.add_argument("--dry-run", action="store_true", help="print what would run and why, run nothing")
    parser.add_argument("--quiet", action="store_true", help="no progress")


def _check_inputs(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_body_model, check_executor, check_filters, check_preset, check_robot

    _given(args).check(args)
    check_body_model(args.body_model)
    check_filters(args.filters)
    check_preset(args.preset)
    check_executor(args.executor, args.address)
    check_robot()


def _run(args: argparse.Namespace) -> int:
    from beat2g1.pipeline import BuildConfig, SplitConfig, build, dry_run

    split = SplitConfig(method=args.split, held_out=tuple(args.val_speakers.split(",")) if args.val_speakers else ())
    config = BuildConfig(retarget_preset=args.preset, filters_config=args.filters, split=split)
    source = _given(args).make(args)
    if args.dry_run:
        for line in dry_run(source, args.out, args.body_model, config):
            print(line)
        return 0
    report = build(source, args.out, args.body_model, config, workers=args.workers, executor=args.executor,
                   address=args.address, progress=not args.quiet, time_limit_s=args.time_limit or None)
    print_build_summary(report)
    return 0


def print_build_summary(report, console=None) -> None:
    """The build's tables: stages run and cached, the dataset per speaker, contact preservation, drops and
    quarantines (to ``console``, a :class:`rich.console.Console`; default: standard output)."""
    import json
    from collections import Counter

    from rich.console import Console
    from rich.table import Table

    stages = Table("stage", "ran", "cached", title=f"build: {report.kept} of {report.clips} clips kept "
                                                   f"from {report.takes} takes")
    for stage in report.cached:
        stages.add_row(stage, str(report.ran.get(stage, 0)), str(report.cached[stage]))
    manifest = json.loads((report.out / "manifest.json").read_text())
    totals = manifest["totals"]
    speakers = Table("speaker", "split", "kept clips", "hours", title="dataset")
    split_of = {s: "val" for s in report.split.get("val_speakers", [])}
    for speaker, row in sorted(totals["per_speaker"].items()):
        speakers.add_row(speaker, split_of.get(speaker, "train"), str(row["clips"]), f"{row['hours']:.3f}")
    speakers.add_row("all", "", str(totals["clips"]), f"{totals['hours']:.3f}", style="bold")
    console = console or Console()
    console.print(stages)
    console.print(speakers)
    if report.contacts:
        console.print(contact_table(report.contacts, "kept clips"))
    dropped = Counter(f for failed in report.dropped.values() for f in failed)
    console.print("dropped by quality filters (clips): " + (", ".join(f"{k} {v}" for k, v in sorted(dropped.items()))
                                                           or "none"))
    for q in report.quarantined:
        console.print(f"[red]quarantined[/red] at {q['stage']}: {q['item']}: {q['error_type']}")
    console.print(f"dataset in {report.out} (manifest.json, shard-*.parquet, statistics.parquet, run_report.json)")


COMMAND = Command(
    name="build", help="build the sharded robot-space dataset from BEAT2 (the main job)",
    description="Segment, retarget, encode and quality-filter every take of a source (a BEAT2 tree, or a folder of "
                "SMPL-X parameter files cut into equal windows with a flagged silent audio track) with cached, "
                "resumable stages; write Parquet shards, manifest.json, statistics.parquet (all clips) and "
                "run_report.json to OUT.",
    arguments=_arguments, run=_run, check_inputs=_check_inputs)
