"""The quality filters' commands: ``filter`` (statistics and decisions for retargeted clips), ``ablate`` (a
threshold grid over stored statistics, :mod:`filters.ablate`) and ``defaults`` (``filters/defaults.toml`` from the
declarations; ``python -m filters`` only)."""

from __future__ import annotations

import argparse
import sys

from beat2g1.command import Command
from filters.ablate import configure_parser as _ablate_arguments
from filters.ablate import run as _ablate


def _filter_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--g1", required=True, help="output folder of `beat2g1 retarget`")
    parser.add_argument("--out", required=True, help="folder for statistics.parquet")
    parser.add_argument("--config", default=None, metavar="TOML",
                        help="filter configuration (default: filters/defaults.toml)")
    parser.add_argument("--quiet", action="store_true", help="no progress")


def _filter_inputs(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_filters, check_retargeted, check_robot

    check_retargeted(args.g1)
    check_filters(args.config, "--config")
    check_robot()


def _filter(args: argparse.Namespace) -> int:
    from filters.config import load_config
    from filters.folder import filter_folder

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


def _defaults_arguments(parser: argparse.ArgumentParser) -> None:
    from filters.config import DEFAULT_CONFIG_PATH

    parser.add_argument("--write", action="store_true", help=f"write it to {DEFAULT_CONFIG_PATH}")


def _defaults(args: argparse.Namespace) -> int:
    from filters.config import DEFAULT_CONFIG_PATH, defaults_toml

    text = defaults_toml()
    if args.write:
        DEFAULT_CONFIG_PATH.write_text(text)
        print(f"wrote {DEFAULT_CONFIG_PATH}")
    else:
        sys.stdout.write(text)
    return 0


FILTER = Command(
    name="filter", help="quality-filter retargeted clips (statistics, then decisions)",
    description="Compute every quality filter's statistics for the clips of `beat2g1 retarget` "
                "(OUT/statistics.parquet, all clips) and decide keep/drop per clip with every failed rule "
                "(<clip>.decision.json).",
    arguments=_filter_arguments, run=_filter, check_inputs=_filter_inputs)
ABLATE = Command(name="ablate", help="apply a threshold grid to stored filter statistics",
                 description="Apply a threshold grid to stored filter statistics without recomputing them: clips "
                             "and hours kept per split and speaker, what each filter drops, as CSV, Markdown and a "
                             "plot.",
                 arguments=_ablate_arguments, run=_ablate)
DEFAULTS = Command(name="defaults", help="the default configuration (TOML) of every registered filter",
                   description="Print (or --write) filters/defaults.toml, generated from the filter declarations.",
                   arguments=_defaults_arguments, run=_defaults)
