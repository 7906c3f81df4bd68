"""``beat2g1 segment``: cut every take of a BEAT2 tree into utterance clips at speech pauses."""

from __future__ import annotations

import argparse

from beat2g1.command import Command
from beat2g1.segment import SegmentConfig


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--beat2", required=True, help="BEAT2 folder (beat_english_v2.0.0 or its parent)")
    parser.add_argument("--out", required=True, help="output folder")
    defaults = SegmentConfig()
    parser.add_argument("--min-pause", type=float, default=defaults.min_pause, help="seconds (default %(default)s)")
    parser.add_argument("--min-frames", type=int, default=defaults.min_clip_frames, help="default %(default)s")
    parser.add_argument("--max-frames", type=int, default=defaults.max_clip_frames, help="default %(default)s")
    parser.add_argument("--quiet", action="store_true", help="no progress")


def _check_inputs(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_beat2

    check_beat2(args.beat2)


def _run(args: argparse.Namespace) -> int:
    from beat2g1.segment import segment_corpus

    config = SegmentConfig(min_pause=args.min_pause, min_clip_frames=args.min_frames, max_clip_frames=args.max_frames)
    outcomes = segment_corpus(args.beat2, args.out, config, progress=not args.quiet)
    _print_summary(outcomes, args.out)
    return 0


def _print_summary(outcomes, out: str) -> None:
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


COMMAND = Command(
    name="segment", help="cut BEAT2 takes into utterance clips at speech pauses",
    description="Split every take of a BEAT2 tree at word-level pauses into clips (motion npz, audio wav, words json) "
                "under OUT/clips.",
    arguments=_arguments, run=_run, check_inputs=_check_inputs)
