"""The benchmark's commands, shared by ``beat2g1`` and ``python -m benchmark``: ``validate`` and ``timed-run``
declared here, ``score`` and ``baselines`` (:mod:`benchmark.scoring.cli`), ``fgd-train`` (:mod:`benchmark.fgd.cli`)
and ``sgdit`` (:mod:`benchmark.baselines.sgdit.cli`) beside their code; :data:`COMMANDS` lists them in order."""

from __future__ import annotations

import argparse
from pathlib import Path

from beat2g1.command import Command
from beat2g1.errors import ConfigurationError
from benchmark.baselines.sgdit.cli import SGDIT
from benchmark.fgd.cli import FGD_TRAIN
from benchmark.scoring.cli import BASELINES, SCORE


def _validate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("submission", help="submission folder")
    parser.add_argument("--dataset", required=True, help="dataset folder (from `beat2g1 build`)")
    parser.add_argument("--split", default="val", help="split the submission answers (default: val)")


def _validate(args: argparse.Namespace) -> int:
    from benchmark.submission import validate

    report = validate(args.submission, args.dataset, split=args.split)
    print(report.to_text())
    return report.exit_code


def _timed_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--output", required=True, help="the submission folder CMD writes")
    parser.add_argument("--json", default=None, help="also write the measurement to this JSON file")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- CMD ARGS...")


def _timed_run(args: argparse.Namespace) -> int:
    import json

    from benchmark.efficiency import timed_run

    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        raise ConfigurationError("give the command to time after --, e.g. -- python predict.py ...")
    run = timed_run(command, args.output)
    print(f"{run.output_frames} output frames in {run.seconds:.2f} s: {run.ms_per_frame:.3f} ms/frame; "
          f"peak RAM increase {run.peak_used_increase_mib:.0f} MiB over an idle {run.baseline_used_mib:.0f} MiB "
          f"(process tree peak RSS {run.peak_tree_rss_mib:.0f} MiB, {run.samples} samples, measuring took "
          f"{run.harness_cpu_seconds:.2f} s CPU); exit {run.returncode}")
    if args.json:
        Path(args.json).write_text(json.dumps(run.to_dict(), indent=1) + "\n")
    return run.returncode


VALIDATE = Command(
    name="validate", help="check a benchmark submission folder and list every problem",
    description="Check SUBMISSION (submission.json + motions/<clip_id>/<k>.npy) against the dataset's split: fields, "
                "clip ids, names, shapes, dtypes, NaN/inf, quaternions, joint limits, samples per input. Prints every "
                "error and warning at once; exit 1 on any error. Never unpickles anything.",
    arguments=_validate_arguments, run=_validate)
TIMED_RUN = Command(
    name="timed-run", help="time a method end to end: ms per output frame and peak RAM increase",
    description="Run CMD (after --) to completion, sampling memory, then count the frames it wrote to OUTPUT (a "
                "submission folder): end-to-end ms per output frame and the peak increase of the system's used "
                "memory over its idle baseline before the launch, as the paper defines them.",
    arguments=_timed_run_arguments, run=_timed_run)
#: The benchmark's commands, in the order ``--help`` lists them.
COMMANDS = (VALIDATE, TIMED_RUN, SCORE, BASELINES, FGD_TRAIN, SGDIT)
