"""The ``beat2g1`` command line: one entry point that lists the commands and dispatches to them.

Each command is declared beside its code (:class:`beat2g1.command.Command`: its parser, what it runs, the shared
inputs it checks); adding one is one module and one line of :data:`COMMANDS`.  A
:class:`~beat2g1.errors.Beat2g1Error` is printed with exit status 2 (:func:`beat2g1.command.run_command_line`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from beat2g1 import __version__, demo_cli, leaderboard_cli, segment_cli
from beat2g1.beat2 import download_cli
from beat2g1.command import Command, run_command_line
from beat2g1.command import build_parser as _build_parser
from beat2g1.dataset import cli as dataset_cli
from beat2g1.export import cli as export_cli
from beat2g1.pipeline import cli as pipeline_cli
from beat2g1.render import cli as render_cli
from beat2g1.retarget import cli as retarget_cli
from beat2g1.robot import cli as robot_cli
from beat2g1.sample import cli as sample_cli
from benchmark.cli import COMMANDS as BENCHMARK_COMMANDS
from filters.cli import ABLATE, FILTER

#: Every command, in the order ``beat2g1 --help`` lists them.
COMMANDS: tuple[Command, ...] = (
    demo_cli.COMMAND, robot_cli.COMMAND, download_cli.COMMAND, sample_cli.COMMAND, segment_cli.COMMAND,
    retarget_cli.COMMAND, FILTER, ABLATE,
    pipeline_cli.COMMAND, export_cli.COMMAND, render_cli.COMMAND, *BENCHMARK_COMMANDS, leaderboard_cli.COMMAND,
    dataset_cli.COMMAND,
)


def build_parser():
    """The ``beat2g1`` parser: every command of :data:`COMMANDS`."""
    return _build_parser("beat2g1", "Rebuild the ECHO-G robot co-speech dataset from BEAT2 and score Unitree G1 "
                         "motion.", COMMANDS, version=f"beat2g1 {__version__}")


def main(argv: Sequence[str] | None = None) -> int:
    return run_command_line(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
