"""A command of the command line, declared once beside the code it runs.

Each command module declares ``COMMAND = Command(name=..., help=..., arguments=..., run=...)``: its parser
(``arguments(parser)`` adds the options), what it runs (``run(args) -> exit status``) and, optionally, the shared
inputs it checks once before any work (``check_inputs(args)``, :mod:`beat2g1.inputs`).  ``beat2g1.cli`` only lists
the commands and dispatches (:func:`run_command_line`): a new command is one module and one line there.  The same
declarations give ``python -m benchmark`` and ``python -m filters`` their commands.

Errors: a :class:`beat2g1.errors.Beat2g1Error` (bad input, configuration, submission, ...) is printed as
``<prog> <command>: <message>`` and the exit status is 2; anything else is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from beat2g1.errors import Beat2g1Error


@dataclass(frozen=True, kw_only=True)
class Command:
    """One subcommand.

    Attributes:
        name: what the user types (``beat2g1 NAME``).
        help: one line in the command list.
        description: the paragraph of ``beat2g1 NAME --help`` (default: ``help``).
        arguments: ``arguments(parser)`` adds the command's arguments (and subcommands) to its parser.
        run: ``run(args) -> exit status``.
        check_inputs: ``check_inputs(args)`` checks the inputs every stage of the command shares, once, before any
            work; raises a :class:`~beat2g1.errors.Beat2g1Error` naming the flag and the fix.
    """

    name: str
    help: str
    description: str = ""
    arguments: Callable[[argparse.ArgumentParser], object]
    run: Callable[[argparse.Namespace], int]
    check_inputs: Callable[[argparse.Namespace], None] | None = None

    def add_to(self, commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
        """Add this command's parser to ``commands`` (an ``add_subparsers()`` result); returns it."""
        # argparse %-formats a command's help line (not its description): declarations write a plain "95%"
        parser = commands.add_parser(self.name, help=self.help.replace("%", "%%"),
                                     description=self.description or self.help)
        self.arguments(parser)
        parser.set_defaults(run=self.run, check_inputs=self.check_inputs, command_name=self.name)
        return parser


def build_parser(prog: str, description: str, commands: Sequence[Command],
                 version: str | None = None) -> argparse.ArgumentParser:
    """The parser of a program with ``commands`` as its subcommands, in that order."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    if version is not None:
        parser.add_argument("--version", action="version", version=version)
    choices = parser.add_subparsers(dest="command_name", required=True, metavar="COMMAND")
    for command in commands:
        command.add_to(choices)
    return parser


def run_command_line(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen command (module docstring); returns the exit status."""
    args = parser.parse_args(argv)
    try:
        if getattr(args, "check_inputs", None) is not None:
            args.check_inputs(args)  # once, before any work
        return args.run(args)
    except Beat2g1Error as error:
        print(f"{parser.prog} {args.command_name}: {error}", file=sys.stderr)
        return 2
