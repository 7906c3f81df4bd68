"""``python -m leaderboard build RESULTS_DIR --out SITE_DIR``: see :mod:`leaderboard.cli`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from leaderboard.cli import configure_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the leaderboard command."""
    parser = argparse.ArgumentParser(prog="python -m leaderboard")
    configure_parser(parser)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
