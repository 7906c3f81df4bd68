"""The build on the sample corpus: 1 vs 2 workers from an empty cache, then a fully cached rebuild.

Usage: python perf/pipeline.py

Prints the wall time of each build, motion frames per second per worker, the 1 -> 2 worker scaling, the
cached rebuild time, and the projected hours for full BEAT2 English (about 6.5 million frames) on 8
cores at the measured per-worker rate and scaling efficiency.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from beat2g1.pipeline import Beat2Source, build
from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus
from filters import StatisticsTable

BEAT2_ENGLISH_FRAMES = 6.5e6


def timed_build(root: Path, out: Path, body: Path, workers: int):
    start = time.perf_counter()
    report = build(Beat2Source(root), out, str(body), workers=workers, progress=False)
    return time.perf_counter() - start, report


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = write_sample_corpus(Path(tmp) / "sample")
        body = Path(tmp) / "sample" / BODY_MODEL_FILE
        rows = {workers: timed_build(root, Path(tmp) / f"w{workers}", body, workers) for workers in (1, 2)}
        cached, _ = timed_build(root, Path(tmp) / "w2", body, 2)
        # Motion frames of every clip that went through the stages (kept and dropped).
        table = StatisticsTable.read_parquet(Path(tmp) / "w1" / "statistics.parquet")
        frames = float(table.column("motion_seconds").sum()) * 30.0
    one, two = rows[1][0], rows[2][0]
    per_worker = frames / one
    scaling = one / two
    efficiency = scaling / 2
    hours = BEAT2_ENGLISH_FRAMES / (per_worker * 8 * efficiency) / 3600
    print(f"sample corpus: {rows[1][1].takes} takes, {rows[1][1].clips} clips, {frames:,.0f} frames of motion")
    print(f"build, empty cache, 1 worker : {one:6.1f} s -> {per_worker:8,.0f} frames/s per worker")
    print(f"build, empty cache, 2 workers: {two:6.1f} s -> {frames / two:8,.0f} frames/s ({scaling:.2f}x of 1 worker)")
    print(f"rebuild, everything cached   : {cached:6.1f} s")
    print(f"projection, BEAT2 English ({BEAT2_ENGLISH_FRAMES / 1e6:.1f} M frames) on 8 cores at "
          f"{efficiency:.0%} per-core efficiency: {hours:.1f} h")


if __name__ == "__main__":
    main()
