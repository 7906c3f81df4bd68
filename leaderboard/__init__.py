"""Static leaderboard site generated from stored result files (reads result JSON only).

Public API: :func:`build_site` (returns a :class:`BuildReport`), :func:`check_results` (returns a
:class:`CheckReport`: every problem of every result file, ``beat2g1 leaderboard check``), and
:func:`configure_parser` / :func:`run` for the ``beat2g1 leaderboard build RESULTS_DIR --out SITE_DIR`` command.
Imports nothing from beat2g1, filters or benchmark.
"""

from leaderboard.check import CheckReport, Problem, check_results
from leaderboard.cli import configure_parser, run
from leaderboard.site import BuildReport, build_site

__all__ = ["BuildReport", "CheckReport", "Problem", "build_site", "check_results", "configure_parser", "run"]
