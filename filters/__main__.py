"""``python -m filters ablate --stats STATS --grid GRID.toml [--out DIR]`` (see :mod:`filters.ablate`) and
``python -m filters defaults [--write]`` (print, or write, ``filters/defaults.toml`` from the declarations)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from filters.ablate import configure_parser
from filters.config import DEFAULT_CONFIG_PATH, defaults_toml


def _defaults(args: argparse.Namespace) -> int:
    text = defaults_toml()
    if args.write:
        DEFAULT_CONFIG_PATH.write_text(text)
        print(f"wrote {DEFAULT_CONFIG_PATH}")
    else:
        sys.stdout.write(text)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m filters", description="Quality filters of beat2g1.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    configure_parser(commands.add_parser("ablate", help="apply a threshold grid to stored statistics"))
    defaults = commands.add_parser("defaults", help="the default configuration (TOML) of every registered filter")
    defaults.add_argument("--write", action="store_true", help=f"write it to {DEFAULT_CONFIG_PATH}")
    defaults.set_defaults(run=_defaults)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
