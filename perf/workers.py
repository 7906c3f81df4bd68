"""What a second build worker costs: CPU per frame of every stage with one worker and with two, and the driver's share.

Usage: python perf/workers.py [--hours 0.3] [--work DIR]

Generates ``beat2g1 sample --hours H`` (once) and builds it three times from an empty cache, each ``beat2g1 build``
in its own process: one worker in the driver's process (``--time-limit 0``: no pool), one pool worker, and two pool
workers.  Per build: wall time, CPU of the whole process tree (``RUSAGE_CHILDREN``), each stage's CPU seconds per
1,000 frames from ``run_report.json`` (summed over the workers: what a stage costs wherever it runs), the driver's
share (the tree's CPU less the stages'), the load average, and whether the manifest, shards and statistics are the
bytes of the first build.  The reference, in the same run: what the machine itself charges a second busy core (a
pure-Python loop alone and beside a copy of itself, :func:`core_sharing`).  Hardware counters (``perf stat``) are
tried and reported as unavailable where the machine does not expose them (a KVM guest here).  Run it with nothing
else running: CPU seconds per frame rise on a loaded machine (shared caches, a busy hypervisor).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
from scale import _digests

BUILDS = (("1 in-process", ("--workers", "1", "--time-limit", "0")), ("1 pool worker", ("--workers", "1")),
          ("2 pool workers", ("--workers", "2")))


def _counters() -> str:
    done = subprocess.run(["perf", "stat", "-x,", "-e", "cycles,instructions,cache-misses", "true"],
                          capture_output=True, text=True) if shutil.which("perf") else None
    if done is None:
        return "perf not installed"
    supported = [line for line in done.stderr.splitlines() if line and "<not supported>" not in line]
    return "perf stat counters available" if supported else "perf stat: cycles, instructions, cache-misses <not " \
                                                            "supported> (no hardware counters in this guest)"


_SPIN = ("import time\nt = time.process_time()\ns = 0\nfor i in range(30_000_000):\n    s += i\n"
         "print(time.process_time() - t)")


def core_sharing(rounds: int = 3) -> tuple[float, float]:
    """The machine's own second-core cost, the reference for the build's: CPU seconds of a pure-Python loop (no
    memory traffic, no library) run alone and with a copy of itself at once, best of ``rounds`` each."""
    def run(copies: int) -> float:
        procs = [subprocess.Popen([sys.executable, "-c", _SPIN], stdout=subprocess.PIPE, text=True)
                 for _ in range(copies)]
        return max(float(p.communicate()[0]) for p in procs)

    return min(run(1) for _ in range(rounds)), min(run(2) for _ in range(rounds))


def build(corpus: Path, out: Path, extra: tuple[str, ...]) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "beat2g1", "build", "--beat2", str(corpus), "--body-model",
                    str(corpus / "standin_body_model.npz"), "--out", str(out), "--quiet", *extra],
                   check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    report = json.loads((out / "run_report.json").read_text())
    seconds = pq.read_table(out / "statistics.parquet", columns=["motion_seconds"]).column("motion_seconds")
    frames = round(30 * float(seconds.to_numpy().sum()))   # every clip through the stages, kept or dropped
    stages = {name: stage["cpu_seconds"] for name, stage in report["stages"].items()}
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "frames": frames, "stages_cpu_s": stages,
            "driver_cpu_s": cpu - sum(stages.values()), "load": os.getloadavg()[0], "digests": _digests(out)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=0.3)
    parser.add_argument("--work", type=Path, default=None)
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="beat2g1-workers-"))
    corpus = work / "corpus"
    if not (corpus / "beat2g1_sample.json").is_file():
        subprocess.run([sys.executable, "-m", "beat2g1", "sample", "--out", str(corpus), "--hours", str(args.hours)],
                       check=True, stdout=subprocess.DEVNULL)
    print(_counters())
    alone, together = core_sharing()
    print(f"reference: a pure-Python loop takes {alone:.2f} CPU s alone, {together:.2f} with a copy on the other core "
          f"({together / alone:.3f}x): what the machine itself charges a second busy core")
    results = {}
    for label, extra in BUILDS:
        out = work / label.replace(" ", "-")
        shutil.rmtree(out, ignore_errors=True)
        results[label] = build(corpus, out, extra)
    first = next(iter(results.values()))
    stages = list(first["stages_cpu_s"])
    print(f"\n{first['frames']} frames built ({args.hours:g} h asked); CPU s per 1,000 frames:")
    print(f"{'build':16s}{'wall s':>8s}{'CPU s':>8s}" + "".join(f"{s:>11s}" for s in stages)
          + f"{'driver':>9s}{'load':>6s}  bytes")
    for label, r in results.items():
        per = [1000 * r["stages_cpu_s"][s] / r["frames"] for s in stages]
        same = "same" if r["digests"] == first["digests"] else "DIFFERENT"
        print(f"{label:16s}{r['wall_s']:8.1f}{r['cpu_s']:8.1f}" + "".join(f"{v:11.3f}" for v in per)
              + f"{1000 * r['driver_cpu_s'] / r['frames']:9.3f}{r['load']:6.2f}  {same}")
    one, two = results["1 pool worker"], results["2 pool workers"]
    stage_ratio = sum(two["stages_cpu_s"].values()) / sum(one["stages_cpu_s"].values())
    print(f"\n2 workers / 1 pool worker: {one['wall_s'] / two['wall_s']:.2f}x faster; CPU "
          f"{two['cpu_s'] / one['cpu_s']:.3f}x (stages {stage_ratio:.3f}x, driver "
          f"{two['driver_cpu_s'] / max(one['driver_cpu_s'], 1e-9):.3f}x)")
    (work / "workers.json").write_text(json.dumps({"core_sharing": {"alone_s": alone, "together_s": together},
                                                   **results}, indent=1))
    print(f"wrote {work / 'workers.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
