"""``beat2g1 leaderboard build|check``: the leaderboard's own ``build`` and ``check``, which joins its file checks
(:mod:`leaderboard.check`) with the benchmark's (:mod:`benchmark.scoring.recheck`: aggregates recomputed from the
per-clip file, the release's official encoder and dataset hashes, self-reported figures).  The leaderboard imports
nothing of the toolkit, so the two meet here, in a command module.
"""

from __future__ import annotations

import argparse
from collections import Counter

import leaderboard.cli
from beat2g1.command import Command
from beat2g1.errors import InputFileError
from leaderboard.check import check_results


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """``build`` (:func:`leaderboard.cli.configure_parser`) and ``check RESULTS [--dataset DIR] [--encoder FILE]``."""
    commands = leaderboard.cli.configure_parser(parser)
    parser.description = "Check result files, then build the static leaderboard site from them."
    check = commands.add_parser(
        "check", help="every problem of every result file, before it goes on the page (exit 1 if any)",
        description="Check every result JSON under RESULTS: its schema, attachments and strings, its comparability "
                    "group, its aggregates and intervals recomputed from its per-clip Parquet with the recorded "
                    "bootstrap, self-reported figures marked as such, clashing entry ids; with --dataset its "
                    "manifest and clip-list hashes and its encoder against the release's official one "
                    "(manifest.json's fgd_encoder), with --encoder against that file. Lists every problem of every "
                    "file in one run; exit 1 if there is any.")
    check.add_argument("results", metavar="RESULTS", help="folder of result files (searched recursively)")
    check.add_argument("--dataset", default=None, metavar="DIR", help="the dataset release the results must be of")
    check.add_argument("--encoder", default=None, metavar="FILE",
                       help="the official FGD encoder file (default: the one the release's manifest names)")
    check.set_defaults(leaderboard_run=run_check)


def run_check(args: argparse.Namespace) -> int:
    """Print every problem, file by file, and a summary; exit 1 if there is any (2: a folder that is not there)."""
    from benchmark.scoring.recheck import open_release, recheck_result

    release = open_release(args.dataset, args.encoder)
    try:
        report = check_results(args.results, verify=lambda raw, per_clip: recheck_result(raw, per_clip, release))
    except FileNotFoundError as error:
        raise InputFileError(f"{error}; pass the folder holding the result files (NAME.json, NAME.clips.parquet)") \
            from None
    for name in report.files:
        problems = [p for p in report.problems if p.file == name]
        print(f"{name}: {'ok' if not problems else f'{len(problems)} problem(s)'}")
        for problem in problems:
            print(f"  {problem.kind}: field {problem.field}: {problem.message}")
    against = [f"release {release.root}" if release.root else None,
               f"encoder {release.official_source}" if release.official_source else None]
    scope = ", ".join(a for a in against if a) or "no release (pass --dataset DIR to check the hashes and encoder)"
    groups = len(set(report.groups.values()))
    if report.ok:
        print(f"{len(report.files)} result file(s), no problem; {groups} comparability group(s); checked against "
              f"{scope}")
        return 0
    counts = Counter(p.kind for p in report.problems)
    bad = len({p.file for p in report.problems})
    print(f"{len(report.problems)} problem(s) in {bad} of {len(report.files)} result file(s) ("
          + ", ".join(f"{kind} {counts[kind]}" for kind in report.kinds()) + f"); checked against {scope}")
    return 1


COMMAND = Command(name="leaderboard", help="check result files and build the static leaderboard site from them",
                  description="Check result files (`check`) and build the leaderboard site (index, one page per "
                              "entry, JSON and CSV downloads) from the result files under RESULTS_DIR (`build`).",
                  arguments=configure_parser, run=leaderboard.cli.run)

__all__ = ["COMMAND", "configure_parser", "run_check"]
