"""The ``beat2g1`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from beat2g1 import __version__
from beat2g1.segment import SegmentConfig

# Preset names are checked against beat2g1.retarget.PRESETS before any work (beat2g1.inputs.check_preset), not
# listed here: importing the retargeter to build the parser would slow every `--help`.
PRESET_HELP = "retargeter configuration, a name in beat2g1.retarget.PRESETS (default: %(default)s)"


def _cmd_demo(args: argparse.Namespace) -> int:
    from beat2g1.demo import run_demo

    result = run_demo(args.out)
    for path in result.written:
        print(f"wrote {path}")
    print(f"sample corpus in {args.out}/sample: {_sample_traits(f'{args.out}/sample/beat2g1_sample.json')}")
    _print_build_summary(result.build)
    print("(the quarantined takes are the sample corpus's deliberately broken files)")
    print(f"verify: {'every shard matches the manifest' if not result.problems else result.problems}")
    for line in result.exports:
        print(line)
    print(f"ablation: {len(result.ablation.settings)} threshold settings in {result.ablation.seconds * 1e3:.1f} ms, "
          f"reports in {args.out}/dataset/ablation")
    if result.benchmark is not None:
        from rich.console import Console

        from benchmark.scoring import results_table

        Console(width=max(160, Console().width)).print(results_table(result.benchmark.records))
        print(f"results in {args.out}/results; FGD encoder sha256 {result.benchmark.encoder_sha256}")
        print(f"leaderboard: open {result.benchmark.site_index}")
    return 0 if not result.problems else 1


def _sample_traits(path: str) -> str:
    """One line on what the sample corpus's clean takes do (from its ``beat2g1_sample.json``)."""
    import json

    meta = json.loads(open(path).read())
    clean = [t for t in meta["takes"] if "defect" not in t and "broken" not in t]
    steps = [s for t in clean for s in t["motion"]["steps"]]
    floors = sorted({t["motion"]["floor_offset_m"] for t in clean} - {0.0})
    return (f"version {meta['sample_version']}, {len(meta['takes'])} takes; the {len(clean)} clean ones take "
            f"{len(steps)} steps (lift {min(s['height'] for s in steps) * 100:.0f}-"
            f"{max(s['height'] for s in steps) * 100:.0f} cm, {min(s['length_m'] for s in steps) * 100:.0f}-"
            f"{max(s['length_m'] for s in steps) * 100:.0f} cm long), dip "
            f"{min(t['motion']['dip']['depth'] for t in clean) * 100:.0f}-"
            f"{max(t['motion']['dip']['depth'] for t in clean) * 100:.0f} cm, one glitch frame each, floors at "
            + ", ".join(f"{f:+.2f} m" for f in floors) + " besides 0")


def _cmd_robot(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from beat2g1.robot import ROBOT_NAME, load_g1

    robot = load_g1(args.mjcf)
    console = Console()
    console.print(f"[bold]{ROBOT_NAME}[/bold]  {robot.asset.mjcf_path}  (source: {robot.asset.source})")
    console.print(f"sha256 {robot.asset.sha256}")
    table = Table("#", "joint", "lower (rad)", "upper (rad)", "standing (rad)")
    for k, name in enumerate(robot.joint_names):
        table.add_row(str(k), name, f"{robot.joint_lower[k]:+.4f}", f"{robot.joint_upper[k]:+.4f}",
                      f"{robot.standing_qpos[7 + k]:+.3f}")
    console.print(table)
    console.print(f"{robot.num_bodies} bodies; standing pelvis height {robot.standing_qpos[2]:.4f} m; "
                  f"{robot.sole_points.shape[1]} sole points per foot at z = "
                  f"{robot.sole_points[..., 2].min():+.3f} m in the foot frame")
    return 0


def _cmd_sample(args: argparse.Namespace) -> int:
    import json

    from rich.console import Console
    from rich.table import Table

    from beat2g1.sample import write_sample_corpus
    from beat2g1.smplx import write_standin_body_model

    console = Console()
    if args.out is None:
        if args.body_model is None:
            raise SystemExit("beat2g1 sample: give --out DIR (corpus and stand-in body model) and/or --body-model PATH")
        console.print(f"wrote stand-in body model (NOT SMPL-X) {write_standin_body_model(args.body_model)}")
        return 0
    root = write_sample_corpus(args.out, body_model=args.body_model)
    meta = json.loads((root.parent / "beat2g1_sample.json").read_text())
    table = Table("take", "audio (s)", "frames", "words", "deliberately bad")
    for take in meta["takes"]:
        bad = take.get("defect", {}).get("kind") or take.get("broken", {}).get("what") or ""
        table.add_row(take["id"], f"{take['audio_seconds']:.1f}", str(take["frames"]), str(take["words"]), bad)
    console.print(table)
    console.print(f"wrote the sample corpus {root} and the stand-in body model (NOT SMPL-X) "
                  f"{root.parent / meta['body_model']}")
    return 0


def _cmd_segment(args: argparse.Namespace) -> int:
    from beat2g1.segment import segment_corpus

    config = SegmentConfig(min_pause=args.min_pause, min_clip_frames=args.min_frames, max_clip_frames=args.max_frames)
    outcomes = segment_corpus(args.beat2, args.out, config, progress=not args.quiet)
    _print_segment_summary(outcomes, args.out)
    return 0


def _print_segment_summary(outcomes, out: str) -> None:
    from collections import defaultdict

    from rich.console import Console
    from rich.table import Table

    rows = defaultdict(lambda: [0, 0, 0, 0, 0, 0])  # takes, quarantined, clips, marked, dropped, frames
    for o in outcomes:
        row = rows[o.speaker]
        row[0] += 1
        row[1] += o.error is not None
        row[2] += len(o.clips)
        row[3] += o.marked
        row[4] += len(o.dropped)
        row[5] += o.frames
    table = Table("speaker", "takes", "quarantined", "clips", "marked", "dropped", "minutes", title="segmentation")
    for speaker, (takes, bad, clips, marked, dropped, frames) in sorted(rows.items()):
        table.add_row(speaker, str(takes), str(bad), str(clips), str(marked), str(dropped), f"{frames / 1800:.2f}")
    total = [sum(r[k] for r in rows.values()) for k in range(6)]
    table.add_row("all", *map(str, total[:5]), f"{total[5] / 1800:.2f}", style="bold")
    console = Console()
    console.print(table)
    for o in outcomes:
        if o.error:
            console.print(f"[red]quarantined[/red] {o.take}: {o.error}")
    console.print(f"clips in {out}/clips, report {out}/segment_report.json")


def _cmd_retarget(args: argparse.Namespace) -> int:
    from beat2g1.retarget import preset
    from beat2g1.retarget.run import retarget_folder, retarget_motions

    if args.clips is not None:
        rows = retarget_folder(args.clips, args.out, args.body_model, preset(args.preset), progress=not args.quiet)
    else:
        rows = retarget_motions(args.motions, args.out, args.body_model, preset(args.preset), up_axis=args.up_axis,
                                fps=args.fps, progress=not args.quiet)
    _print_retarget_summary(rows, args.preset, args.out)
    return 0


def _motion_flags_only_with_motions(args: argparse.Namespace, source: str) -> None:
    from beat2g1.inputs import InputError

    given = [flag for flag, value in (("--up-axis", args.up_axis), ("--fps", args.fps)) if value is not None]
    if given:
        raise InputError(" and ".join(given), f"describe SMPL-X parameter files: use them with --motions, not {source}")


def _add_motion_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--up-axis", choices=["y", "z"], default=None,
                        help="up axis of files that do not fix it (smplx-package npz); PHUMA/BEAT2 are y, AMASS z")
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate of files that store none (replaces PHUMA's 30 fps); resampled to 30")


def _print_retarget_summary(rows: list[dict], name: str, out: str) -> None:
    from rich.console import Console
    from rich.table import Table

    done = [r for r in rows if r["error"] is None]
    table = Table("clips", "frames", "mean error (mm)", "solves/frame", "capped", "unreached", "hand penetration",
                  "mean jerk (m/s^3)", title=f"retargeting ({name})")
    frames = sum(r["frames"] for r in done) or 1
    table.add_row(str(len(done)), str(frames), f"{1000 * np.mean([r['mean_error'] for r in done] or [0]):.2f}",
                  f"{sum(r['iterations'] * r['frames'] for r in done) / frames:.2f}",
                  str(sum(r["capped"] for r in done)), str(sum(r["unreached"] for r in done)),
                  str(sum(r["penetration"] for r in done)), f"{np.mean([r['jerk'] for r in done] or [0]):.2f}")
    console = Console()
    console.print(table)
    if done:
        from beat2g1.retarget.report import contact_summary

        console.print(_contact_table(contact_summary([r["contacts"] for r in done], [r["frames"] for r in done])))
    for r in rows:
        if r["error"]:
            console.print(f"[red]quarantined[/red] {r['clip_id']}: {r['error']}")
    console.print(f"G1 clips in {out}/clips, report {out}/retarget_report.json")


def _cmd_filter(args: argparse.Namespace) -> int:
    from filters import filter_folder, load_config

    table, decisions, quarantined = filter_folder(args.g1, args.out, load_config(args.config),
                                                  progress=not args.quiet)
    speakers = {table.row(i)["clip_id"]: table.row(i)["speaker"] for i in range(len(table))}
    _print_filter_summary(decisions, speakers, quarantined, f"{args.out}/statistics.parquet")
    return 0


def _print_filter_summary(decisions, speaker_of: dict[str, str], quarantined: list, stats: str) -> None:
    from collections import Counter

    from rich.console import Console
    from rich.table import Table

    table = Table("speaker", "clips", "kept", "dropped", "dropped by (clips)", title="quality filters")
    for speaker in sorted(set(speaker_of.values())):
        mine = [d for d in decisions if speaker_of[d.clip_id] == speaker]
        reasons = Counter(f for d in mine for f in d.failed_filters)
        table.add_row(speaker, str(len(mine)), str(sum(d.keep for d in mine)), str(sum(not d.keep for d in mine)),
                      ", ".join(f"{name} {count}" for name, count in sorted(reasons.items())))
    table.add_row("all", str(len(decisions)), str(sum(d.keep for d in decisions)),
                  str(sum(not d.keep for d in decisions)), "", style="bold")
    console = Console()
    console.print(table)
    for q in quarantined:
        console.print(f"[red]quarantined[/red] {q}")
    console.print(f"statistics of all clips in {stats}; each decision beside its clip (*.decision.json)")


def _cmd_build(args: argparse.Namespace) -> int:
    from beat2g1.pipeline import BuildConfig, SplitConfig, build, dry_run

    split = SplitConfig(method=args.split, held_out=tuple(args.val_speakers.split(",")) if args.val_speakers else ())
    config = BuildConfig(retarget_preset=args.preset, filters_config=args.filters, split=split)
    if args.motions is not None:
        from beat2g1.pipeline import MotionsConfig, build_motions, dry_run_motions

        source = MotionsConfig(up_axis=args.up_axis, fps=args.fps)
        if args.dry_run:
            for line in dry_run_motions(args.motions, args.out, args.body_model, config, source):
                print(line)
            return 0
        report = build_motions(args.motions, args.out, args.body_model, config, source, workers=args.workers,
                               executor=args.executor, address=args.address, progress=not args.quiet)
        _print_build_summary(report)
        return 0
    if args.dry_run:
        for line in dry_run(args.beat2, args.out, args.body_model, config):
            print(line)
        return 0
    report = build(args.beat2, args.out, args.body_model, config, workers=args.workers, executor=args.executor,
                   address=args.address, progress=not args.quiet)
    _print_build_summary(report)
    return 0


def _contact_table(summary: dict, clips: str = "clips"):
    """The retarget report's contact preservation, frame-weighted over clips, as a rich table."""
    from rich.table import Table

    table = Table("contact preservation", "value", title=f"retargeting, frame-weighted over the {clips} (sole "
                  "height and speed on the subject's planted frames)")
    for label, value in summary.items():
        table.add_row(label, "-" if value is None else f"{value:.3f}")
    return table


def _print_build_summary(report) -> None:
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
    console = Console()
    console.print(stages)
    console.print(speakers)
    if report.contacts:
        console.print(_contact_table(report.contacts, "kept clips"))
    dropped = Counter(f for failed in report.dropped.values() for f in failed)
    console.print("dropped by quality filters (clips): " + (", ".join(f"{k} {v}" for k, v in sorted(dropped.items()))
                                                           or "none"))
    for q in report.quarantined:
        console.print(f"[red]quarantined[/red] at {q['stage']}: {q['item']}: {q['error_type']}")
    console.print(f"dataset in {report.out} (manifest.json, shard-*.parquet, statistics.parquet, run_report.json)")


def _cmd_export(args: argparse.Namespace) -> int:
    """``beat2g1 export``: a dataset's clips or a submission's motions to a tracker's format, speech beside."""
    from pathlib import Path

    from beat2g1.dataset import open_dataset
    from beat2g1.export import (
        ExportConfig,
        ExportError,
        check_output,
        dataset_clips,
        dataset_source_record,
        export_clips,
        select_clip_ids,
    )
    from beat2g1.robot import load_g1

    try:
        samples = "all" if args.samples == "all" else int(args.samples)
    except ValueError:
        samples = args.samples
    clip_ids = [c for c in (args.clips or "").split(",") if c] or None
    try:
        config = ExportConfig(args.format, args.fps, samples)
        check_output(args.out, args.overwrite)
        source = Path(args.source)
        if (source / "manifest.json").is_file():
            if args.dataset is not None or samples != 1:
                raise ExportError("--dataset/--samples: SOURCE is a dataset (one motion per clip); they apply to a "
                                  "submission")
            dataset = open_dataset(source)
            clips = dataset_clips(dataset, select_clip_ids(dataset, args.split, clip_ids))
            record = dataset_source_record(dataset)
        elif (source / "submission.json").is_file():
            from benchmark.export_source import (
                open_for_export,
                select_submission_clips,
                submission_clips,
                submission_samples,
                submission_source_record,
            )

            if args.dataset is None:
                raise ExportError("--dataset: SOURCE is a submission; name the dataset it was made for (its speech "
                                  "and reference clips), e.g. --dataset demo_out/dataset")
            dataset, submission = open_dataset(args.dataset), open_for_export(source)
            count = submission_samples(submission, config.samples)
            chosen = select_submission_clips(submission, dataset, args.split, clip_ids, count)
            clips = submission_clips(submission, dataset, chosen, count)
            record = submission_source_record(submission, dataset)
        else:
            raise ExportError(f"SOURCE: {source} holds neither manifest.json (a dataset) nor submission.json (a "
                              "benchmark submission)")
        report = export_clips(clips, args.out, config, load_g1(), record, overwrite=args.overwrite)
    except (ExportError, FileNotFoundError) as error:
        print(f"beat2g1 export: {error}", file=sys.stderr)
        return 2
    print(f"exported {len(report.clips)} clips as {config.format} ({len(report.files)} files) to {report.out} in "
          f"{report.seconds:.1f} s; list in {report.out}/export_manifest.json")
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from beat2g1.dataset import verify

    problems = verify(args.dataset)
    for problem in problems:
        print(f"{args.dataset}: {problem}", file=sys.stderr)
    print(f"{args.dataset}: {'OK, every shard matches the manifest' if not problems else f'{len(problems)} problems'}")
    return 1 if problems else 0


# Shared inputs: what every stage of a command reads, checked once before its first take (beat2g1.inputs); a
# problem is a usage error (exit 2) naming the flag, the file and the fix.  Per-take and per-clip problems stay
# quarantined by the stages.  Commands without such inputs set no ``check_inputs``.
def _inputs_segment(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_beat2

    check_beat2(args.beat2)


def _inputs_retarget(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_body_model, check_clips, check_motions, check_preset, check_robot

    if args.clips is not None:
        _motion_flags_only_with_motions(args, "--clips")
        check_clips(args.clips)
    else:
        check_motions(args.motions, folder_only=False)
    check_body_model(args.body_model)
    check_preset(args.preset)
    check_robot()


def _inputs_filter(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_filters, check_retargeted, check_robot

    check_retargeted(args.g1)
    check_filters(args.config, "--config")
    check_robot()


def _inputs_build(args: argparse.Namespace) -> None:
    from beat2g1.inputs import (
        check_beat2,
        check_body_model,
        check_executor,
        check_filters,
        check_motions,
        check_preset,
        check_robot,
    )

    if args.motions is not None:
        check_motions(args.motions)
    else:
        _motion_flags_only_with_motions(args, "--beat2")
        check_beat2(args.beat2)
    check_body_model(args.body_model)
    check_filters(args.filters)
    check_preset(args.preset)
    check_executor(args.executor, args.address)
    check_robot()


def _inputs_score(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_body_model, check_preset, check_robot

    if args.body_model:
        check_body_model(args.body_model)
        check_preset(args.retarget_preset, "--retarget-preset")
    check_robot()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="beat2g1",
        description="Rebuild the ECHO-G robot co-speech dataset from BEAT2 and score Unitree G1 motion.",
    )
    parser.add_argument("--version", action="version", version=f"beat2g1 {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = commands.add_parser("demo", help="run the end-to-end demo on the embedded sample corpus",
                               description="Load the G1 and write stick-figure previews of a few poses (with the "
                                           "robot asset's sha256), generate the sample corpus in BEAT2 format, "
                                           "segment it into utterance clips, retarget them to the G1, quality-filter "
                                           "them and run a threshold ablation; then train the FGD encoder, score the "
                                           "reference rows and a small SGDiT trained for a few minutes, and build the "
                                           "leaderboard site, all under OUT.")
    demo.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    demo.set_defaults(run=_cmd_demo)

    robot = commands.add_parser("robot", help="show the G1 model: asset, hash, joints, limits",
                                description="Print the resolved G1 MJCF, its sha256, joint order and limits, "
                                            "the standing pose and the sole points.")
    robot.add_argument("--mjcf", default=None, help="G1 MJCF to load (default: $BEAT2G1_G1_MJCF or mjlab's)")
    robot.set_defaults(run=_cmd_robot)

    sample = commands.add_parser("sample", help="generate the embedded sample corpus (BEAT2 format)",
                                 description="Write a deterministic, synthetic BEAT2-format tree (speech-like audio, "
                                             "MFA-style TextGrids, SMPL-X motion, a split CSV, deliberately bad takes "
                                             "and files) and the stand-in body model, which is NOT SMPL-X.")
    sample.add_argument("--out", default=None, help="folder to write beat_english_v2.0.0/ into")
    sample.add_argument("--body-model", default=None, metavar="PATH",
                        help="where to write the stand-in body model (default: OUT/standin_body_model.npz)")
    sample.set_defaults(run=_cmd_sample)

    segment = commands.add_parser("segment", help="cut BEAT2 takes into utterance clips at speech pauses",
                                  description="Split every take of a BEAT2 tree at word-level pauses into clips "
                                              "(motion npz, audio wav, words json) under OUT/clips.")
    segment.add_argument("--beat2", required=True, help="BEAT2 folder (beat_english_v2.0.0 or its parent)")
    segment.add_argument("--out", required=True, help="output folder")
    defaults = SegmentConfig()
    segment.add_argument("--min-pause", type=float, default=defaults.min_pause, help="seconds (default %(default)s)")
    segment.add_argument("--min-frames", type=int, default=defaults.min_clip_frames, help="default %(default)s")
    segment.add_argument("--max-frames", type=int, default=defaults.max_clip_frames, help="default %(default)s")
    segment.add_argument("--quiet", action="store_true", help="no progress bar")
    segment.set_defaults(run=_cmd_segment, check_inputs=_inputs_segment)

    retarget = commands.add_parser("retarget", help="retarget SMPL-X clips to the G1 with mink IK",
                                   description="Retarget every clip in CLIPS (from `beat2g1 segment`), or every "
                                               "SMPL-X parameter file in MOTIONS (one clip per file, no audio), to "
                                               "G1 qpos, with a per-clip report (errors, iterations, limits, hand "
                                               "clearance).")
    inputs = retarget.add_mutually_exclusive_group(required=True)
    inputs.add_argument("--clips", default=None, help="folder of clips (OUT/clips of `beat2g1 segment`)")
    inputs.add_argument("--motions", default=None, metavar="PATH",
                        help="an SMPL-X parameter file or a folder of them (.npy PHUMA, .npz AMASS / smplx / BEAT2)")
    _add_motion_flags(retarget)
    retarget.add_argument("--out", required=True, help="output folder")
    retarget.add_argument("--body-model", required=True, metavar="PATH",
                          help="SMPL-X model file (your SMPLX_NEUTRAL_2020.npz, or the sample's stand-in)")
    retarget.add_argument("--preset", default="default", help=PRESET_HELP)
    retarget.add_argument("--quiet", action="store_true", help="no progress bar")
    retarget.set_defaults(run=_cmd_retarget, check_inputs=_inputs_retarget)

    quality = commands.add_parser("filter", help="quality-filter retargeted clips (statistics, then decisions)",
                                  description="Compute every quality filter's statistics for the clips of "
                                              "`beat2g1 retarget` (OUT/statistics.parquet, all clips) and decide "
                                              "keep/drop per clip with every failed rule (<clip>.decision.json).")
    quality.add_argument("--g1", required=True, help="output folder of `beat2g1 retarget`")
    quality.add_argument("--out", required=True, help="folder for statistics.parquet")
    quality.add_argument("--config", default=None, metavar="TOML",
                         help="filter configuration (default: filters/defaults.toml)")
    quality.add_argument("--quiet", action="store_true", help="no progress bar")
    quality.set_defaults(run=_cmd_filter, check_inputs=_inputs_filter)

    from filters.ablate import configure_parser

    configure_parser(commands.add_parser("ablate", help="apply a threshold grid to stored filter statistics"))

    make = commands.add_parser("build", help="build the sharded robot-space dataset from BEAT2 (the main job)",
                               description="Segment, retarget, encode and quality-filter every take of a BEAT2 "
                                           "tree (or every SMPL-X parameter file of a folder, cut into equal windows, "
                                           "with a flagged silent audio track) with cached, resumable stages; write "
                                           "Parquet shards, manifest.json, statistics.parquet (all clips) and "
                                           "run_report.json to OUT.")
    sources = make.add_mutually_exclusive_group(required=True)
    sources.add_argument("--beat2", default=None, help="BEAT2 folder (beat_english_v2.0.0 or its parent)")
    sources.add_argument("--motions", default=None, metavar="DIR",
                         help="folder of SMPL-X parameter files (.npy PHUMA, .npz AMASS / smplx / BEAT2); speaker = "
                              "the file's folder below DIR, or 'motions'")
    _add_motion_flags(make)
    make.add_argument("--out", required=True, help="dataset folder (the stage cache lives in OUT/cache)")
    make.add_argument("--body-model", required=True, metavar="PATH", help="SMPL-X model file (or the stand-in)")
    make.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    make.add_argument("--executor", default="local",
                      help="where takes run, a name in beat2g1.pipeline.executors.EXECUTORS (default: %(default)s)")
    make.add_argument("--address", default=None, help="Ray cluster address (default: start a local instance)")
    make.add_argument("--preset", default="default", help=PRESET_HELP)
    make.add_argument("--filters", default=None, metavar="TOML", help="filter configuration")
    make.add_argument("--split", choices=["speakers", "csv"], default="speakers",
                      help="speaker-held-out (default) or the train_test_split.csv of BEAT2 (or of DIR for "
                           "--motions: columns id,type with the file's take id)")
    make.add_argument("--val-speakers", default=None, metavar="A,B,C",
                      help="held-out speakers, e.g. 2_scott,... (default: the 3 with the highest ids)")
    make.add_argument("--dry-run", action="store_true", help="print what would run and why, run nothing")
    make.add_argument("--quiet", action="store_true", help="no progress bars")
    make.set_defaults(run=_cmd_build, check_inputs=_inputs_build)

    from beat2g1.export.formats import FORMATS

    export = commands.add_parser("export", help="export clips to a G1 tracker's format (mjlab, csv, gmr) with speech",
                                 description="Write a dataset's clips (by --split / --clips) or a benchmark "
                                             "submission's motions to a tracker's format, each with <clip>.wav (16 "
                                             "kHz) and <clip>.json (words, transcript, source, robot hash, config), "
                                             "and export_manifest.json. Formats: " + "; ".join(
                                                 f"{f.name}: {f.reader}" for f in FORMATS.values()) + ".")
    export.add_argument("source", metavar="SOURCE", help="a dataset folder or a benchmark submission folder")
    export.add_argument("--format", required=True, choices=list(FORMATS), help="output format")
    export.add_argument("--out", required=True, help="output folder (new or empty, else --overwrite)")
    export.add_argument("--fps", type=float, default=None,
                        help="output frame rate (default: 50 for mjlab as its converter, else the native 30)")
    export.add_argument("--split", default=None, help="only the clips of this split")
    export.add_argument("--clips", default=None, metavar="ID,ID", help="only these clip ids")
    export.add_argument("--dataset", default=None, metavar="DIR", help="the dataset a submission SOURCE belongs to")
    export.add_argument("--samples", default="1", metavar="N|all",
                        help="samples per input from a submission (default 1: sample 0)")
    export.add_argument("--overwrite", action="store_true", help="replace the contents of a non-empty --out")
    export.set_defaults(run=_cmd_export)

    import benchmark.cli

    benchmark.cli.add_commands(commands)
    commands.choices["score"].set_defaults(check_inputs=_inputs_score)

    import leaderboard

    board = commands.add_parser("leaderboard", help="build the static leaderboard site from result files",
                                description="Build the leaderboard site (index, one page per entry, JSON and CSV "
                                            "downloads) from the result files under RESULTS_DIR.")
    leaderboard.configure_parser(board)

    check = commands.add_parser("verify", help="check a dataset's shards against its manifest",
                                description="Recompute every shard's sha256 and row count and compare them with "
                                            "manifest.json; exit 1 and list every problem if anything differs.")
    check.add_argument("dataset", help="dataset folder (manifest.json + shard-*.parquet)")
    check.set_defaults(run=_cmd_verify)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from beat2g1.beat2 import Beat2Error
    from beat2g1.inputs import InputError
    from beat2g1.robot import RobotAssetError
    from beat2g1.smplx import BodyModelError
    from benchmark.scoring import ScoreError
    from benchmark.submission import SubmissionFormatError
    from filters import ConfigError

    try:
        if getattr(args, "check_inputs", None) is not None:
            args.check_inputs(args)  # once, before any work
        return args.run(args)
    except (InputError, RobotAssetError, Beat2Error, BodyModelError, ConfigError, ScoreError,
            SubmissionFormatError) as error:
        print(f"beat2g1 {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
