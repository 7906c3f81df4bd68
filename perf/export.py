"""Export speed and memory: the whole dataset to mjlab at 50 fps (issue 17's figure: <= 10 s on 2 cores, memory flat
in the number of clips), beside the same export of a quarter of the clips in the same run.

    python perf/export.py [DATASET_DIR]

Without DATASET_DIR it builds the sample corpus's dataset in a temporary folder first (not timed).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

SNIPPET = """
import resource, sys, time
from beat2g1.dataset import open_dataset
from beat2g1.export import ExportConfig, dataset_clips, export_clips
from beat2g1.robot import load_g1
dataset, robot = open_dataset(sys.argv[1]), load_g1()
ids = dataset.clip_ids[: int(sys.argv[3])]
start = time.perf_counter()
report = export_clips(dataset_clips(dataset, ids), sys.argv[2], ExportConfig("mjlab", 50.0), robot)
frames = sum(dataset[c].num_frames for c in ids)
print(f"{len(ids)} {frames} {time.perf_counter() - start:.3f} {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}")
"""


def run(dataset: str, clips: int) -> tuple[int, int, float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        line = subprocess.run([sys.executable, "-c", SNIPPET, dataset, str(Path(tmp) / "out"), str(clips)],
                              check=True, capture_output=True, text=True).stdout.split()
    return int(line[0]), int(line[1]), float(line[2]), int(line[3])


def sample_dataset(root: Path) -> str:
    """The sample corpus's dataset, built under ``root`` (the demo's inputs)."""
    from beat2g1.pipeline import Beat2Source, BuildConfig, build
    from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus

    corpus = write_sample_corpus(root / "sample")
    build(Beat2Source(corpus), root / "dataset", root / "sample" / BODY_MODEL_FILE, BuildConfig(), progress=False)
    return str(root / "dataset")


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        measure(sys.argv[1] if len(sys.argv) > 1 else sample_dataset(Path(tmp)))


def measure(dataset: str) -> None:
    from beat2g1.dataset import open_dataset

    total = len(open_dataset(dataset))
    start = time.perf_counter()
    for clips in (max(1, total // 4), total):
        n, frames, seconds, rss_kb = run(dataset, clips)
        print(f"export mjlab 50 fps: {n:4d} clips, {frames:6d} frames (30 fps) in {seconds:5.2f} s "
              f"({frames / seconds:,.0f} source frames/s), peak RSS {rss_kb / 1024:6.1f} MiB")
    print(f"(each run in its own process; the peak RSS includes the interpreter and libraries; "
          f"{time.perf_counter() - start:.1f} s in all)")


if __name__ == "__main__":
    main()
