"""``beat2g1 export``: a dataset's clips or a submission's motions to a G1 tracker's format, speech beside.

What SOURCE is, each export source decides (:meth:`~beat2g1.export.dataset_source.ExportSource.matches`): a dataset
(:data:`beat2g1.export.dataset_source.DATASET`) or a benchmark submission (``benchmark.export_source.SUBMISSION``,
adapted on the benchmark side); this command only asks them in turn.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from beat2g1.command import Command
from beat2g1.export.formats import FORMATS


def export_sources() -> tuple:
    """The sources ``beat2g1 export`` reads, asked in this order."""
    from beat2g1.export.dataset_source import DATASET
    from benchmark.export_source import SUBMISSION

    return DATASET, SUBMISSION


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="SOURCE", help="a dataset folder or a benchmark submission folder")
    parser.add_argument("--format", required=True, choices=list(FORMATS), help="output format")
    parser.add_argument("--out", required=True, help="output folder (new or empty, else --overwrite)")
    parser.add_argument("--fps", type=float, default=None,
                        help="output frame rate (default: 50 for mjlab as its converter, else the native 30)")
    parser.add_argument("--split", default=None, help="only the clips of this split")
    parser.add_argument("--clips", default=None, metavar="ID,ID", help="only these clip ids")
    parser.add_argument("--dataset", default=None, metavar="DIR", help="the dataset a submission SOURCE belongs to")
    parser.add_argument("--samples", default="1", metavar="N|all",
                        help="samples per input from a submission (default 1: sample 0)")
    parser.add_argument("--overwrite", action="store_true", help="replace the contents of a non-empty --out")


def _run(args: argparse.Namespace) -> int:
    from beat2g1.export import ExportConfig, ExportError, check_output, export_clips
    from beat2g1.robot import load_g1

    try:
        samples = "all" if args.samples == "all" else int(args.samples)
    except ValueError:  # not a number: ExportConfig names it
        samples = args.samples
    clip_ids = [c for c in (args.clips or "").split(",") if c] or None
    config = ExportConfig(args.format, args.fps, samples)
    check_output(args.out, args.overwrite)
    folder, sources = Path(args.source), export_sources()
    source = next((s for s in sources if s.matches(folder)), None)
    if source is None:
        raise ExportError(f"SOURCE: {folder} is neither " + " nor ".join(s.kind for s in sources))
    clips, record = source.open(folder, dataset=args.dataset, split=args.split, clip_ids=clip_ids,
                                samples=config.samples)
    report = export_clips(clips, args.out, config, load_g1(), record, overwrite=args.overwrite)
    print(f"exported {len(report.clips)} clips as {config.format} ({len(report.files)} files) to {report.out} in "
          f"{report.seconds:.1f} s; list in {report.out}/export_manifest.json")
    return 0


COMMAND = Command(
    name="export", help="export clips to a G1 tracker's format (mjlab, csv, gmr) with speech",
    description="Write a dataset's clips (by --split / --clips) or a benchmark submission's motions to a tracker's "
                "format, each with <clip>.wav (16 kHz) and <clip>.json (words, transcript, source, robot hash, "
                "config), and export_manifest.json. Formats: " + "; ".join(
                    f"{f.name}: {f.reader}" for f in FORMATS.values()) + ".",
    arguments=_arguments, run=_run)
