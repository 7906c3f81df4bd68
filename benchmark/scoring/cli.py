"""``beat2g1 score`` and ``beat2g1 baselines``: their parsers and what they run (:data:`SCORE`, :data:`BASELINES`)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from beat2g1.command import Command
from beat2g1.errors import ConfigurationError, InputFileError
from benchmark.fgd import ENCODER_FILE
from benchmark.scoring.metric_set import METRIC_SET
from benchmark.scoring.result import read_result, results_table
from benchmark.scoring.run import score_to_file, write_and_score_reference_rows
from benchmark.scoring.score import ScoreConfig, ScoreError, prepare_reference


def _encoder(args: argparse.Namespace):
    """Load the FGD encoder; warn on stderr when it is not the one the dataset's manifest names as official."""
    from benchmark.fgd import encoder_warning, load_encoder

    path = Path(args.encoder) if args.encoder else Path(args.dataset) / ENCODER_FILE
    if not path.is_file():
        raise ScoreError(f"{path}: no FGD encoder; train one with `beat2g1 fgd-train --dataset {args.dataset}` or pass "
                         "--encoder PATH (scores with different encoders are never comparable)")
    try:
        encoder = load_encoder(path)
        warning = encoder_warning(args.dataset, path, encoder.sha256)
    except InputFileError as error:  # a bad encoder file, or a dataset without a readable manifest
        raise ScoreError(str(error)) from error
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    return encoder


def _print(records: list[dict]) -> None:
    from rich.console import Console

    Console(width=max(160, Console().width)).print(results_table(records))


def configure_score_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``beat2g1 score``."""
    parser.add_argument("submission", help="submission folder (submission.json + motions/)")
    parser.add_argument("--dataset", required=True, help="dataset folder (from `beat2g1 build`)")
    parser.add_argument("--out", default=None, help="result file to write, NAME.json (NAME.clips.parquet beside it)")
    parser.add_argument("--verify", default=None, metavar="RESULT.json",
                        help="instead of writing a result, score SUBMISSION again and compare with RESULT.json: "
                             "'identical', or every field that differs (exit 1)")
    parser.add_argument("--encoder", default=None,
                        help=f"FGD encoder (default: DATASET/{ENCODER_FILE}, from `beat2g1 fgd-train`)")
    parser.add_argument("--split", default="val", help="evaluated split (default: val)")
    parser.add_argument("--efficiency", default=None, metavar="JSON",
                        help="`beat2g1 timed-run --json` record of the method's run (ms/frame, peak RAM)")
    parser.add_argument("--previews", type=int, default=3, help="clips to render as preview animations (default 3)")
    parser.add_argument("--id", default=None, help="leaderboard entry id (default: from the method name)")
    parser.add_argument("--kind", choices=("submission", "baseline", "reference"), default="submission")
    parser.add_argument("--body-model", default=None, metavar="PATH",
                        help="SMPL-X body model (.npz), needed for smplx submissions (retargeted to the G1)")
    parser.add_argument("--retarget-preset", default="default", help="retarget preset for smplx submissions")


def _verify(args: argparse.Namespace, encoder, efficiency, retargeter) -> int:
    """``beat2g1 score --verify``: re-score, print 'identical' or every difference; exit 0 or 1."""
    from benchmark.scoring.verify import verify_result

    record = read_result(args.verify) if Path(args.verify).is_file() else None
    if record is None:
        raise ScoreError(f"{args.verify}: no such result file (--verify); pass the NAME.json `beat2g1 score` wrote")
    reference = prepare_reference(args.dataset, ScoreConfig(split=record["dataset"]["split"]))
    try:
        verification = verify_result(args.verify, args.submission, reference, encoder, efficiency=efficiency,
                                     retargeter=retargeter)
    except ScoreError as error:
        print(error)
        return 1
    print(verification.encoder_line())
    for field, why in verification.not_compared.items():
        print(f"not compared: {field}: {why}")
    if verification.identical:
        print(f"{args.verify}: identical (re-scored {args.submission})")
        return 0
    print(f"{args.verify}: {len(verification.differences)} field(s) differ from re-scoring {args.submission}:")
    for difference in verification.differences:
        print(f"  {difference}")
    return 1


def run_score(args: argparse.Namespace) -> int:
    """``beat2g1 score``: validate, score, print the table, write the result; exit 1 if it does not validate.
    With ``--verify``, re-score and compare instead (:mod:`benchmark.scoring.verify`)."""
    if (args.out is None) == (args.verify is None):
        raise ScoreError("give --out RESULT.json (score and write) or --verify RESULT.json (re-score and compare), "
                         "one of them")
    config = ScoreConfig(split=args.split)
    retargeter = None
    if args.body_model:
        from beat2g1.retarget import Retargeter, preset
        from beat2g1.smplx import load_body_model

        retargeter = Retargeter(load_body_model(args.body_model), preset(args.retarget_preset))
    efficiency = json.loads(Path(args.efficiency).read_text()) if args.efficiency else None
    start = time.perf_counter()
    encoder = _encoder(args)  # a missing encoder is a usage error (exit 2), not an invalid submission
    if args.verify is not None:
        return _verify(args, encoder, efficiency, retargeter)
    reference = prepare_reference(args.dataset, config)
    try:
        result = score_to_file(args.submission, reference, encoder, args.out, config, previews=args.previews,
                               entry_id=args.id, kind=args.kind, efficiency=efficiency, retargeter=retargeter)
    except ScoreError as error:
        print(error)
        return 1
    _print([result.record])
    encoder_hash = result.record["encoder"]["sha256"][:12]
    print(f"wrote {args.out} in {time.perf_counter() - start:.1f} s (FGD encoder {encoder_hash})")
    return 0


def configure_baselines_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``beat2g1 baselines``."""
    parser.add_argument("--dataset", required=True, help="dataset folder (from `beat2g1 build`)")
    parser.add_argument("--out", required=True, help="folder for the reference-row submissions (one per row)")
    parser.add_argument("--split", default="val", help="split to answer (default: val)")
    parser.add_argument("--results", default=None, metavar="DIR",
                        help="also score every row into DIR/<id>.json (needs the FGD encoder)")
    parser.add_argument("--encoder", default=None, help=f"FGD encoder (default: DATASET/{ENCODER_FILE})")
    parser.add_argument("--previews", type=int, default=2, help="preview animations per scored row (default 2)")
    parser.add_argument("--workers", type=int, default=1,
                        help="rows scored at once, each in its own process (default 1: this process)")


def run_baselines(args: argparse.Namespace) -> int:
    """``beat2g1 baselines``: write (and optionally score) ground truth and the simple baselines."""
    if args.workers < 1:
        raise ConfigurationError(f"--workers must be >= 1, got {args.workers}")
    records = write_and_score_reference_rows(args.dataset, args.out, args.results, args.split,
                                             _encoder(args) if args.results else None, args.previews,
                                             workers=args.workers)
    if records:
        _print(records)
    return 0


def _check_score_inputs(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_body_model, check_preset, check_robot

    if args.body_model:
        check_body_model(args.body_model)
        check_preset(args.retarget_preset, "--retarget-preset")
    check_robot()


SCORE = Command(
    name="score", help="score a submission: every metric of the paper with 95% intervals, written as a result file",
    description="Validate SUBMISSION against the dataset's split, score it (" + ", ".join(m.label for m in METRIC_SET)
                + ") with 95% intervals, print the table and write RESULT.json with per-clip values in "
                  "RESULT.clips.parquet and preview animations in RESULT.previews/. With --verify RESULT.json "
                  "instead of --out, score it again and compare with that result file.",
    arguments=configure_score_parser, run=run_score, check_inputs=_check_score_inputs)
BASELINES = Command(
    name="baselines", help="write (and score) the reference rows: ground truth, mean pose, random clip, audio energy",
    description="Write the ground truth and the simple baselines of benchmark.baselines.simple as submissions under "
                "OUT/<id>/, and with --results score each into RESULTS/<id>.json.",
    arguments=configure_baselines_parser, run=run_baselines)
