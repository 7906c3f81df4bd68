"""``python -m benchmark COMMAND``: the benchmark's commands without the dataset-building ones."""

import argparse
import sys

from benchmark.cli import add_commands


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark", description="Validate, time, score and baselines "
                                     "for Unitree G1 co-speech motion (see `beat2g1 --help` for everything).")
    add_commands(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    args = parser.parse_args(argv)
    from benchmark.scoring import ScoreError
    from benchmark.submission import SubmissionFormatError

    try:
        return args.run(args)
    except (ScoreError, SubmissionFormatError) as error:
        print(f"python -m benchmark {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
