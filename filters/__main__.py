"""``python -m filters ablate --stats STATS --grid GRID.toml [--out DIR]`` (see :mod:`filters.ablate`) and
``python -m filters defaults [--write]`` (print, or write, ``filters/defaults.toml`` from the declarations)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from beat2g1.command import build_parser, run_command_line
from filters.cli import ABLATE, DEFAULTS


def main(argv: Sequence[str] | None = None) -> int:
    return run_command_line(build_parser("python -m filters", "Quality filters of beat2g1.", (ABLATE, DEFAULTS)), argv)


if __name__ == "__main__":
    sys.exit(main())
