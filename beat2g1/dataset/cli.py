"""``beat2g1 verify``: a dataset's shards against its manifest."""

from __future__ import annotations

import argparse
import sys

from beat2g1.command import Command


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dataset", help="dataset folder (manifest.json + shard-*.parquet)")


def _run(args: argparse.Namespace) -> int:
    from beat2g1.dataset import verify

    problems = verify(args.dataset)
    for problem in problems:
        print(f"{args.dataset}: {problem}", file=sys.stderr)
    print(f"{args.dataset}: {'OK, every shard matches the manifest' if not problems else f'{len(problems)} problems'}")
    return 1 if problems else 0


COMMAND = Command(
    name="verify", help="check a dataset's shards against its manifest",
    description="Recompute every shard's sha256 and row count and compare them with manifest.json; exit 1 and list "
                "every problem if anything differs.",
    arguments=_arguments, run=_run)
