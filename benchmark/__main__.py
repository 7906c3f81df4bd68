"""``python -m benchmark COMMAND``: the benchmark's commands without the dataset-building ones."""

import sys

from beat2g1.command import build_parser, run_command_line
from benchmark.cli import COMMANDS


def main(argv: list[str] | None = None) -> int:
    parser = build_parser("python -m benchmark", "Validate, time, score and baselines for Unitree G1 co-speech motion "
                          "(see `beat2g1 --help` for everything).", COMMANDS)
    return run_command_line(parser, argv)


if __name__ == "__main__":
    sys.exit(main())
