"""Command line: ``beat2g1 leaderboard build RESULTS_DIR --out SITE_DIR`` (and ``python -m leaderboard build``).

``beat2g1 leaderboard check`` joins this package's file checks (:mod:`leaderboard.check`) with the benchmark's, so
it is added to these subcommands by the toolkit's command line (:mod:`beat2g1.leaderboard_cli`).
"""

from __future__ import annotations

import argparse
import sys

from leaderboard.site import build_site


def configure_parser(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    """Add the ``build`` subcommand to ``parser`` (the ``leaderboard`` command's parser), set :func:`run` as its
    handler; returns the subcommands, for more to be added."""
    parser.description = "Build the static leaderboard site from stored result files."
    commands = parser.add_subparsers(dest="leaderboard_command", required=True, metavar="COMMAND")
    build = commands.add_parser("build", help="build the static site from a folder of result files",
                                description="Read every result JSON under RESULTS_DIR (validated against "
                                            "leaderboard/schema/result.schema.json) and write index.html, one page "
                                            "per entry, results.json and results.csv to SITE_DIR.")
    build.add_argument("results_dir", metavar="RESULTS_DIR", help="folder of result files (searched recursively)")
    build.add_argument("--out", required=True, metavar="SITE_DIR", help="output folder for the static site")
    build.add_argument("--strict", action="store_true", help="exit 1 when any result file was skipped")
    build.set_defaults(leaderboard_run=run_build)
    parser.set_defaults(run=run)
    return commands


def run(args: argparse.Namespace) -> int:
    """Run the chosen ``leaderboard`` subcommand."""
    return args.leaderboard_run(args)


def run_build(args: argparse.Namespace) -> int:
    """Build the site from parsed arguments; print skipped files and warnings; 0 on success, 2 on a bad folder."""
    try:
        report = build_site(args.results_dir, args.out)
    except FileNotFoundError as error:
        print(f"leaderboard: {error}", file=sys.stderr)
        return 2
    for skipped in report.skipped:
        print(f"leaderboard: {skipped}", file=sys.stderr)
    for warning in report.warnings:
        print(f"leaderboard: warning: {warning}", file=sys.stderr)
    print(f"{len(report.entries)} entries in {len(report.groups)} comparability group(s); "
          f"{len(report.skipped)} result file(s) skipped; site in {report.out_dir} (open {report.index})")
    return 1 if (args.strict and report.skipped) else 0
