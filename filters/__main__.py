"""``python -m filters ablate --stats STATS --grid GRID.toml [--out DIR]``: see :mod:`filters.ablate`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from filters.ablate import configure_parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m filters", description="Quality filters of beat2g1.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    configure_parser(commands.add_parser("ablate", help="apply a threshold grid to stored statistics"))
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
