"""The benchmark's commands, shared by ``beat2g1`` and ``python -m benchmark``: ``validate``, ``timed-run``,
``score``, ``baselines``, ``fgd-train`` and ``sgdit`` (heavy modules are imported when a command runs)."""

from __future__ import annotations

import argparse
from pathlib import Path


def _cmd_validate(args: argparse.Namespace) -> int:
    from benchmark.submission import validate

    report = validate(args.submission, args.dataset, split=args.split)
    print(report.to_text())
    return report.exit_code


def _cmd_timed_run(args: argparse.Namespace) -> int:
    import json

    from benchmark.efficiency import timed_run

    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        raise SystemExit("timed-run: give the command to time after --, e.g. -- python predict.py ...")
    run = timed_run(command, args.output)
    print(f"{run.output_frames} output frames in {run.seconds:.2f} s: {run.ms_per_frame:.3f} ms/frame; "
          f"peak RAM increase {run.peak_used_increase_mib:.0f} MiB over an idle {run.baseline_used_mib:.0f} MiB "
          f"(process tree peak RSS {run.peak_tree_rss_mib:.0f} MiB, {run.samples} samples); exit {run.returncode}")
    if args.json:
        Path(args.json).write_text(json.dumps(run.to_dict(), indent=1) + "\n")
    return run.returncode


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Add the benchmark's subcommands to ``commands`` (an ``add_subparsers()`` result); each sets ``run``."""
    check_submission = commands.add_parser(
        "validate", help="check a benchmark submission folder and list every problem",
        description="Check SUBMISSION (submission.json + motions/<clip_id>/<k>.npy) against the dataset's split: "
                    "fields, clip ids, names, shapes, dtypes, NaN/inf, quaternions, joint limits, samples per input. "
                    "Prints every error and warning at once; exit 1 on any error. Never unpickles anything.")
    check_submission.add_argument("submission", help="submission folder")
    check_submission.add_argument("--dataset", required=True, help="dataset folder (from `beat2g1 build`)")
    check_submission.add_argument("--split", default="val", help="split the submission answers (default: val)")
    check_submission.set_defaults(run=_cmd_validate)

    timing = commands.add_parser(
        "timed-run", help="time a method end to end: ms per output frame and peak RAM increase",
        description="Run CMD (after --) to completion, sampling memory, then count the frames it wrote to "
                    "OUTPUT (a submission folder): end-to-end ms per output frame and the peak increase of the "
                    "system's used memory over its idle baseline before the launch, as the paper defines them.")
    timing.add_argument("--output", required=True, help="the submission folder CMD writes")
    timing.add_argument("--json", default=None, help="also write the measurement to this JSON file")
    timing.add_argument("command", nargs=argparse.REMAINDER, help="-- CMD ARGS...")
    timing.set_defaults(run=_cmd_timed_run)

    from benchmark.scoring.cli import configure_baselines_parser, configure_score_parser, run_baselines, run_score

    score = commands.add_parser(
        "score", help="score a submission: every metric of the paper with 95%% intervals, written as a result file",
        description="Validate SUBMISSION against the dataset's split, score it (FGD, ΔDiv, MM, ΔBA, ΔJerk, foot error, "
                    "contact sliding, efficiency) with 95%% intervals, print the table and write RESULT.json with "
                    "per-clip values in RESULT.clips.parquet and preview animations in RESULT.previews/.")
    configure_score_parser(score)
    score.set_defaults(run=run_score)

    baselines = commands.add_parser(
        "baselines", help="write (and score) the reference rows: ground truth, mean pose, random clip, audio energy",
        description="Write the ground truth and the simple baselines of benchmark.baselines.simple as submissions "
                    "under OUT/<id>/, and with --results score each into RESULTS/<id>.json.")
    configure_baselines_parser(baselines)
    baselines.set_defaults(run=run_baselines)

    from benchmark.baselines.sgdit import cli as sgdit_cli
    from benchmark.fgd import cli as fgd_cli

    fgd_cli.configure_parser(commands.add_parser(
        "fgd-train", help="train the FGD encoder on a dataset's training split (safetensors + sha256)"))
    sgdit = commands.add_parser("sgdit", help="the reference SGDiT baseline: train, predict into a submission",
                                description="Train the paper's SGDiT with rectified flow matching on a dataset's "
                                            "train split, and sample it into a benchmark submission.")
    sgdit_cli.configure_parser(sgdit)
    sgdit.set_defaults(run=sgdit_cli.run)
