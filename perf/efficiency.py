"""What the efficiency harness costs the run it measures: the harness's own CPU time and the measured command's
wall time, with the process tree re-listed at every sample (version 1's way) and every ``tree_refresh_s``
(version 2, the default).

The command is a CPU-bound child using every core (``--threads``, default all) for a fixed amount of work, so a
harness that takes CPU from it shows as a longer run. The two ways run alternately, ``--rounds`` times each, in
one process, so the ratio is a same-run ratio.

Usage: ``python perf/efficiency.py [--rounds 3] [--work-s 4]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
from pathlib import Path

from benchmark.efficiency import EfficiencyConfig, timed_run

# Fixed work per thread (loops calibrated below), then one 10-frame motion file so that frames are counted.
CHILD = """
import sys, threading, time
from pathlib import Path
import numpy as np
loops, threads = int(sys.argv[2]), int(sys.argv[3])
def work():
    a = np.random.default_rng(0).normal(size=(200, 200))
    for _ in range(loops):
        a = np.tanh(a @ a.T * 1e-3)
pool = [threading.Thread(target=work) for _ in range(threads)]
[t.start() for t in pool]; [t.join() for t in pool]
out = Path(sys.argv[1]) / "motions" / "clip-000000"
out.mkdir(parents=True, exist_ok=True)
np.save(out / "0.npy", np.zeros((10, 39)))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--work-s", type=float, default=4.0, help="the child's work, seconds on an idle machine")
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    args = parser.parse_args()
    os.environ.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    ways = {"every sample (v1)": dataclasses.replace(EfficiencyConfig(), tree_refresh_s=0.0),
            "every tree_refresh_s (v2)": EfficiencyConfig()}
    with tempfile.TemporaryDirectory() as tmp:
        # Loops per second of work from two probes, so that the interpreter's start is not counted as work.
        start, probe = (timed_run([sys.executable, "-c", CHILD, tmp, str(n), str(args.threads)], tmp).seconds
                        for n in (0, 400))
        loops = max(1, round(400 * args.work_s / max(probe - start, 1e-3)))
        runs: dict[str, list] = {name: [] for name in ways}
        for _ in range(args.rounds):
            for name, config in ways.items():
                out = Path(tmp) / name.split()[0]
                runs[name].append(timed_run([sys.executable, "-c", CHILD, str(out), str(loops), str(args.threads)],
                                            out, config))
    print(f"child: {args.threads} busy threads, {loops} loops each; {args.rounds} rounds, median")
    base = statistics.median(run.seconds for run in runs["every sample (v1)"])
    for name, done in runs.items():
        seconds = statistics.median(run.seconds for run in done)
        cpu = statistics.median(run.harness_cpu_seconds for run in done)
        print(f"  tree re-listed {name:26s} command {seconds:6.2f} s ({seconds / base:.2f}x v1); harness CPU "
              f"{cpu:5.2f} s = {cpu / seconds:5.1%} of a core; {statistics.median(r.samples for r in done):.0f} "
              f"samples; peak tree RSS {statistics.median(r.peak_tree_rss_mib for r in done):.0f} MiB")


if __name__ == "__main__":
    main()
