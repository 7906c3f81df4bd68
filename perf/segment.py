"""Segmenting the embedded sample corpus: wall time of ``segment_corpus`` (read, segment, write clips).

Usage: python perf/segment.py [--repeats 3]
The corpus is generated once into a temporary folder (not timed); each repeat segments it into a
fresh output folder, one process, and the best time is reported beside the corpus size.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from beat2g1.sample import write_sample_corpus
from beat2g1.segment import segment_corpus


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        root = write_sample_corpus(Path(tmp) / "sample")
        generate = time.perf_counter() - start
        best, outcomes = float("inf"), []
        for k in range(args.repeats):
            start = time.perf_counter()
            outcomes = segment_corpus(root, Path(tmp) / f"out{k}", progress=False)
            best = min(best, time.perf_counter() - start)
    clips = sum(len(o.clips) for o in outcomes)
    minutes = sum(o.frames for o in outcomes) / 1800
    print(f"sample corpus: generated in {generate:.2f} s; {len(outcomes)} takes")
    print(f"segment_corpus: {best:.3f} s (best of {args.repeats}) -> {clips} clips, {minutes:.1f} min of motion, "
          f"{sum(o.error is not None for o in outcomes)} takes quarantined")


if __name__ == "__main__":
    main()
