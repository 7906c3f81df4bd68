"""How a build's time, memory and disk grow with the corpus, measured, and the full BEAT2 rebuild projected from it.

Usage: python perf/scale.py [--unit-speakers 2] [--unit-takes 1] [--take-seconds 30,60] [--scales 1,3,9]
                            [--parallel-scales 3] [--score-hours 1] [--no-score] [--work DIR]

The 1x corpus is ``beat2g1 sample --speakers S --takes-per-speaker M`` with S = ``--unit-speakers`` and M =
``--unit-takes``; the k x corpus has k S speakers (at most 30; the sample's six speakers with their defect and broken
takes come first; beyond the default corpus's takes a broken take comes with every three clean ones).  The default
unit (2 speakers x 1 take) is a ninth of the default sample corpus' clean takes, so the 9x corpus is about the
default corpus' size; it is sized from the CPU seconds per frame measured on this
2-core machine (see the README's "Scale") to fit 20 minutes on 2 idle cores.  ``--take-seconds MIN,MAX`` draws
shorter takes (:class:`beat2g1.sample.SampleConfig`'s take length; the same generator) where that does not fit, e.g.
on a loaded machine.  Every build runs in a fresh interpreter (its own peak RSS), with an empty cache unless said.
CPU seconds (the workers' and the driver's own) are reported beside wall time: on a shared machine they are the
cost a dedicated core would take, and the projection uses them.

1. Builds every scale with 1 worker (``local`` executor, one worker process), and the ``--parallel-scales`` with 2
   local workers and with Ray (2 local workers, ``ray.init(num_cpus=2)``).  Per build: frames (every clip that
   went through the stages, kept or dropped), wall time, end-to-end frames/s per worker, per stage frames/s per
   worker (``run_report.json``'s compute seconds, summed over workers), peak RSS of the driver
   (``ru_maxrss``) and of each worker (sampled every 0.25 s; local workers also by ``RUSAGE_CHILDREN``), and disk
   per hour of kept motion (shards, cache, statistics table), and the shard layout against its target.
2. Rebuilds the largest 1-worker build (everything cached): time and the cache's hit rate per stage.
3. Starts the largest build with 2 workers as ``beat2g1 build``, SIGKILLs the driver once about half of the clips
   are retargeted, checks that its workers are gone within 5 s, resumes it, and compares the bytes with the
   uninterrupted build and the entries the resume computed with what was unfinished.
4. Builds the real BEAT2 take (tests/data/real/beat2) and 16 copies of the PHUMA kick
   (tests/data/real/phuma_kick.npy, 146 frames) with 1 worker: their per stage frames/s beside the sample's.
5. ``perf/score.py --dataset`` on the largest dataset: the ``score`` time for one hour of motion.
6. Fits lines (least squares) to wall time, worker CPU, driver CPU and peak driver RSS against frames over the
   1-worker builds, and projects full BEAT2 (6.5 M frames) on 8 workers from a worker's start (the fit's
   intercept) and the cost per frame of the sample's and the real motion (assumptions printed with it).
   ``--analyse WORK/scale.json`` prints this part again from a run's saved figures.

Timings on a shared machine are noisy: the load average is printed beside each build.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "tests" / "data" / "real"
BEAT2_FRAMES = 6.5e6  # BEAT2 English, about 60 h at 30 fps
BEAT2_HOURS = 60.0
TARGET_S = 30 * 60  # the target for the full rebuild
PROJECTED_WORKERS = 8
MB = 2**20
KICK_COPIES = 16


def _du(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) if path.exists() else 0


def _digests(out: Path) -> dict[str, str]:
    names = ["manifest.json", "statistics.parquet", *sorted(p.name for p in out.glob("shard-*.parquet"))]
    return {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in names}


class _RssSampler:
    """Peak RSS and CPU seconds of every descendant of this process, sampled every ``period`` seconds in a
    thread."""

    def __init__(self, period: float = 0.25):
        import psutil

        self._me, self.peaks, self.kinds, self.cpu = psutil.Process(), {}, {}, {}
        self.own_cpu = 0.0  # this thread's CPU seconds, taken off the driver's
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)

    def _run(self, period: float) -> None:
        import psutil

        while not self._stop.wait(period):
            for child in self._me.children(recursive=True):
                try:
                    rss, command, times = child.memory_info().rss, child.cmdline(), child.cpu_times()
                except psutil.Error:
                    continue
                self.cpu[child.pid] = times.user + times.system
                self.peaks[child.pid] = max(self.peaks.get(child.pid, 0), rss)
                self.kinds.setdefault(child.pid, "ray" if command and command[0].startswith("ray::") else
                                      "local" if child.ppid() == self._me.pid else "other")
            self.own_cpu = time.thread_time()

    def __enter__(self) -> _RssSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def child_build(spec: dict) -> dict:
    """One build in this (fresh) interpreter; returns its figures."""
    from beat2g1.pipeline import STAGE_NAMES, Beat2Source, MotionsConfig, MotionsSource, build
    from beat2g1.pipeline.executors import DEFAULT_TIME_LIMIT_S
    from filters import StatisticsTable

    out = Path(spec["out"])
    source = (MotionsSource(spec["motions"], MotionsConfig()) if "motions" in spec else Beat2Source(spec["beat2"]))
    if spec["executor"] == "ray":
        import ray

        ray.init(num_cpus=spec["workers"], include_dashboard=False, log_to_driver=False, configure_logging=False)
    with _RssSampler() as sampler:
        start = time.perf_counter()
        report = build(source, out, spec["body"], workers=spec["workers"], executor=spec["executor"],
                       progress=False, time_limit_s=DEFAULT_TIME_LIMIT_S)
        wall = time.perf_counter() - start
    workers = [rss for pid, rss in sampler.peaks.items() if sampler.kinds[pid] == spec["executor"]]
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    if spec["executor"] == "local":
        workers.append(children.ru_maxrss * 1024)
        worker_cpu = children.ru_utime + children.ru_stime
    else:
        worker_cpu = sum(cpu for pid, cpu in sampler.cpu.items() if sampler.kinds[pid] == "ray")
    run = json.loads((out / "run_report.json").read_text())
    table = StatisticsTable.read_parquet(out / "statistics.parquet") if (out / "statistics.parquet").exists() else None
    manifest = json.loads((out / "manifest.json").read_text())
    shards = [(out / s["name"]) for s in manifest["shards"]]
    import pyarrow.parquet as pq

    groups = [(md.num_rows, md.total_byte_size) for s in shards
              for md in (pq.ParquetFile(s).metadata.row_group(i) for i in range(pq.ParquetFile(s).num_row_groups))]
    return {
        "wall_s": wall, "takes": report.takes, "clips": report.clips, "kept": report.kept,
        "frames": float(table.column("motion_seconds").sum() * 30.0) if table is not None else 0.0,
        "kept_hours": manifest["totals"]["hours"],
        "stages": {name: run["stages"][name] for name in STAGE_NAMES}, "cached": report.cached,
        "ran": report.ran, "driver_rss": me.ru_maxrss * 1024,
        "driver_cpu_s": me.ru_utime + me.ru_stime - sampler.own_cpu, "sampler_cpu_s": sampler.own_cpu,
        "worker_cpu_s": worker_cpu,
        "worker_rss": max(workers, default=0), "workers_seen": len(workers),
        "shards_bytes": sum(s.stat().st_size for s in shards), "shards": [(s["rows"], s["bytes"])
                                                                           for s in manifest["shards"]],
        "row_groups": groups, "cache_bytes": _du(out / "cache"),
        "statistics_bytes": (out / "statistics.parquet").stat().st_size if table is not None else 0,
        "quarantined": len(report.quarantined), "load": os.getloadavg()[0],
    }


def run_child(**spec) -> dict:
    result = subprocess.run([sys.executable, __file__, "--child", json.dumps(spec)], capture_output=True, text=True,
                            cwd=ROOT)
    if result.returncode:
        sys.exit(f"child build failed:\n{result.stdout}\n{result.stderr}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def _cpu(r: dict) -> float:
    """CPU seconds of the whole build: driver and workers."""
    return r["driver_cpu_s"] + r["worker_cpu_s"]


def _row(label: str, r: dict, workers: int) -> str:
    per_stage = " ".join(f"{r['frames'] / s['cpu_seconds']:7.0f}" if s["cpu_seconds"] else "      -"
                         for s in r["stages"].values())  # in stage order
    return (f"  {label:<16} {r['takes']:4d} {r['clips']:5d} {r['frames']:7.0f} {r['wall_s']:7.1f} "
            f"{r['frames'] / r['wall_s'] / workers:6.1f} {r['driver_cpu_s']:6.1f} {r['worker_cpu_s']:7.1f} "
            f"{r['frames'] / _cpu(r):6.1f}  {per_stage}  {r['driver_rss'] / MB:6.0f} {r['worker_rss'] / MB:6.0f}  "
            f"{r['load']:5.1f}")


HEADER = (f"  {'build':<16} {'takes':>4} {'clips':>5} {'frames':>7} {'wall s':>7} {'fr/s/w':>6} {'CPU s':>6} "
          f"{'':>7} {'fr/CPU':>6}  {'per stage frames per CPU s':<23}  {'peak RSS MB':>13}  {'load':>5}\n"
          f"  {'':<16} {'':>4} {'':>5} {'':>7} {'':>7} {'':>6} {'driver':>6} {'workers':>7} {'':>6}  "
          f"{'segment':>7} {'retarg':>7} {'statist':>7}  {'driver':>6} {'worker':>6}")


def _disk(r: dict) -> str:
    hours = r["kept_hours"] or float("nan")
    return (f"shards {r['shards_bytes'] / MB / hours:7.1f}  cache {r['cache_bytes'] / MB / hours:7.1f}  "
            f"statistics {r['statistics_bytes'] / MB / hours:5.2f} MB per hour of kept motion "
            f"({r['kept_hours'] * 60:.1f} kept minutes)")


def kill_and_resume(root: Path, body: Path, out: Path, clips: int, reference: Path) -> None:
    import psutil

    command = [sys.executable, "-m", "beat2g1", "build", "--beat2", str(root), "--out", str(out), "--body-model",
               str(body), "--workers", "2", "--quiet"]
    driver = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    published = lambda: [p for p in (out / "cache" / "retarget").glob("*/*") if not p.name.startswith(".")]  # noqa: E731
    workers: list = []
    while driver.poll() is None and len(published()) < clips // 2:
        workers = psutil.Process(driver.pid).children() or workers
        time.sleep(0.2)
    if driver.poll() is not None:
        print("  the build finished before it could be killed midway")
        return
    done_before = len(published())
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    killed_at = time.monotonic()

    def alive(process) -> bool:
        try:
            return process.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    while any(alive(w) for w in workers) and time.monotonic() - killed_at < 5:
        time.sleep(0.05)
    left = [w.pid for w in workers if alive(w)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    print(f"  killed the driver after {done_before} of {clips} clips were retargeted; of its {len(workers)} "
          f"workers {len(left)} were alive 5 s later" + (" (killed now)" if left else
                                                         f" (gone after {time.monotonic() - killed_at:.2f} s)"))
    resumed = run_child(beat2=str(root), body=str(body), out=str(out), workers=2, executor="local")
    redo = resumed["ran"].get("retarget", 0)
    same = _digests(out) == _digests(reference)
    print(f"  resumed: retarget ran {redo} clips (unfinished: {clips - done_before}, +/- the ones in flight at the "
          f"kill), {resumed['wall_s']:.1f} s; shards, statistics and manifest byte-identical to the uninterrupted "
          f"build: {same}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--unit-speakers", type=int, default=2)
    parser.add_argument("--unit-takes", type=int, default=1)
    parser.add_argument("--scales", default="1,3,9")
    parser.add_argument("--parallel-scales", default="3")
    parser.add_argument("--take-seconds", default="30,60", help="MIN,MAX length of a generated take (s)")
    parser.add_argument("--score-hours", type=float, default=1.0, help="hours of motion perf/score.py scores "
                        "(its figures are scaled to one hour)")
    parser.add_argument("--no-score", action="store_true")
    parser.add_argument("--work", default=None)
    parser.add_argument("--analyse", default=None, metavar="SCALE_JSON",
                        help="print only part 6 again from the scale.json of an earlier run")
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child_build(json.loads(args.child))))
        return
    if args.analyse:
        saved = json.loads(Path(args.analyse).read_text())
        single = {int(k): v for k, v in saved["single"].items()}
        _growth(sorted(single), single, {int(k): v for k, v in saved["pairs"].items()}, saved["real"], max(single))
        return
    from beat2g1.sample import BODY_MODEL_FILE, CorpusSize, SampleConfig, write_sample_corpus

    began = time.perf_counter()
    work = Path(args.work or tempfile.mkdtemp(prefix="beat2g1-perf-scale-"))
    scales = [int(s) for s in args.scales.split(",")]
    parallel = [int(s) for s in args.parallel_scales.split(",") if s]
    print(f"work folder {work}; {os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f} at start")
    corpora = {}
    for scale in sorted(set(scales) | set(parallel)):
        start = time.perf_counter()
        size = CorpusSize(speakers=min(30, args.unit_speakers * scale), takes_per_speaker=args.unit_takes)
        shortest, longest = (float(x) for x in args.take_seconds.split(","))
        config = SampleConfig(min_take_seconds=shortest, max_take_seconds=longest)
        corpora[scale] = write_sample_corpus(work / f"corpus-{scale}x", config, size=size)
        print(f"corpus {scale}x ({size.speakers} speakers x {size.takes_per_speaker} takes): "
              f"{time.perf_counter() - start:.1f} s to generate")
    body = work / f"corpus-{scales[0]}x" / BODY_MODEL_FILE

    print("\n1. builds (empty cache)\n" + HEADER)
    single = {}
    for scale in scales:
        single[scale] = run_child(beat2=str(corpora[scale]), body=str(body), out=str(work / f"w1-{scale}x"),
                                  workers=1, executor="local")
        print(_row(f"{scale}x 1 worker", single[scale], 1), flush=True)
    pairs = {}
    for scale in parallel:
        pairs[scale] = {executor: run_child(beat2=str(corpora[scale]), body=str(body),
                                            out=str(work / f"{executor}2-{scale}x"), workers=2, executor=executor)
                        for executor in ("local", "ray")}
        for executor, r in pairs[scale].items():
            print(_row(f"{scale}x 2 {executor}", r, 2), flush=True)
    print("\n  disk per hour of kept motion:")
    for scale, r in single.items():
        print(f"  {scale}x: {_disk(r)}")
    largest = max(scales)
    layout = single[largest]
    from beat2g1.dataset.shards import DEFAULT_TARGET_BYTES, ROW_GROUP_ROWS

    rows = [g[0] for g in layout["row_groups"]]
    print(f"  shard layout at {largest}x: {len(layout['shards'])} shard(s) (rows, bytes) {layout['shards']} against "
          f"the target of {DEFAULT_TARGET_BYTES / MB:.0f} MiB per shard; row groups of {ROW_GROUP_ROWS} rows: "
          f"{rows.count(ROW_GROUP_ROWS)} full, {len(rows) - rows.count(ROW_GROUP_ROWS)} last-partial, "
          f"{np.mean([g[1] for g in layout['row_groups']]) / MB:.1f} MiB uncompressed per row group on average")

    print("\n2. second run of the largest 1-worker build (everything cached)")
    again = run_child(beat2=str(corpora[largest]), body=str(body), out=str(work / f"w1-{largest}x"), workers=1,
                      executor="local")
    hits = {name: s["cached"] / max(1, s["cached"] + s["ran"]) for name, s in again["stages"].items()}
    print(f"  {again['wall_s']:.1f} s (first run {single[largest]['wall_s']:.1f} s); hit rate "
          + ", ".join(f"{k} {v:.0%}" for k, v in hits.items())
          + f" (failed takes are never cached: they run again); cache {again['cache_bytes'] / MB:.1f} MB")

    print(f"\n3. the {largest}x build with 2 workers, its driver SIGKILLed midway, then resumed")
    kill_and_resume(corpora[largest], body, work / f"killed-{largest}x", single[largest]["clips"],
                    work / f"w1-{largest}x")

    print("\n4. real motion, 1 worker (per stage frames/s per worker from compute seconds)\n" + HEADER)
    kick = work / "kick"  # 16 copies (146 frames each, their own take ids): enough frames to tell from the start
    kick.mkdir(exist_ok=True)
    for copy in range(KICK_COPIES):
        shutil.copy(REAL / "phuma_kick.npy", kick / f"phuma_kick_{copy:02d}.npy")
    real = {"real BEAT2 take": run_child(beat2=str(REAL / "beat2"), body=str(body), out=str(work / "real-take"),
                                         workers=1, executor="local"),
            f"PHUMA kick x{KICK_COPIES}": run_child(motions=str(kick), body=str(body), out=str(work / "kick-build"),
                                                    workers=1, executor="local")}
    for label, r in real.items():
        print(_row(label[:16], r, 1))
    print(_row(f"sample {largest}x", single[largest], 1))

    score_hour = None
    if not args.no_score:
        print("\n5. score time for one hour of motion (perf/score.py on the largest dataset)")
        result = subprocess.run([sys.executable, str(ROOT / "perf" / "score.py"), "--dataset",
                                 str(work / f"w1-{largest}x"), "--work", str(work / "score"), "--hours",
                                 str(args.score_hours)], capture_output=True,
                                text=True, cwd=ROOT)
        line = next((x for x in result.stdout.splitlines() if x.startswith("one hour:")), None)
        print("  " + (line or f"perf/score.py failed:\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}"))
        score_hour = line

    (work / "scale.json").write_text(json.dumps({"single": single, "pairs": pairs, "real": real, "again": again},
                                                indent=1))
    print(f"\n6. growth and projection (every figure above: {work / 'scale.json'})")
    _growth(scales, single, pairs, real, largest)
    print(f"\ntotal {time.perf_counter() - began:.0f} s; load average {os.getloadavg()[0]:.1f} at the end"
          + ("" if score_hour else " (score skipped)"))


def _fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares ``y = a + b x``: ``(a, b)`` (one point: through the origin)."""
    if len(x) < 2:
        return 0.0, float(y[0] / x[0])
    slope, intercept = np.polyfit(x, y, 1)
    return float(intercept), float(slope)


def _growth(scales: list[int], single: dict, pairs: dict, real: dict, largest: int) -> None:
    frames = np.array([single[s]["frames"] for s in scales])
    wall = np.array([single[s]["wall_s"] for s in scales])
    worker_cpu = np.array([single[s]["worker_cpu_s"] for s in scales])
    driver_cpu = np.array([single[s]["driver_cpu_s"] for s in scales])
    driver = np.array([single[s]["driver_rss"] for s in scales], float)
    worker = np.array([single[s]["worker_rss"] for s in scales], float)

    def relative(values: np.ndarray) -> str:
        return ", ".join(f"{s}x {v / values[0]:.2f}" for s, v in zip(scales, values, strict=True))

    print(f"  per frame relative to 1x: CPU {relative((worker_cpu + driver_cpu) / frames)}; wall "
          f"{relative(wall / frames)}")
    print(f"  peak RSS relative to 1x: driver {relative(driver)}; worker {relative(worker)}")
    a, b = _fit(frames, wall)
    wa, wb = _fit(frames, worker_cpu)
    da, db = _fit(frames, driver_cpu)
    ra, rb = _fit(frames, driver)
    print(f"  fits, 1 worker: wall = {a:.1f} s + {b * 1e3:.2f} ms x frames; worker CPU = {wa:.1f} s (its start: body "
          f"model, retargeter, filters, first clips) + {wb * 1e3:.2f} ms x frames ({1 / wb:.0f} frames per CPU s); "
          f"driver CPU = {da:.1f} s + {db * 1e3:.3f} ms x frames; driver RSS = {ra / MB:.0f} MB + {rb / 1e3:.1f} kB "
          "x frames")
    from beat2g1.dataset.shards import ROW_GROUP_ROWS

    if single[largest]["kept"] <= ROW_GROUP_ROWS:
        print(f"  (the largest build keeps {single[largest]['kept']} clips, within the one row group of "
              f"{ROW_GROUP_ROWS} clips the shard writer holds before writing it: the driver's growth here is that "
              "buffer, which stops at one row group; the RSS fit is not extrapolated)")
    for scale, pair in pairs.items():
        local, ray = pair["local"], pair["ray"]
        line = f"  {scale}x, 2 workers: "
        if scale in single:
            one = single[scale]
            line += (f"wall {one['wall_s'] / local['wall_s']:.2f}x faster than 1 worker; workers' CPU "
                     f"{local['worker_cpu_s']:.1f} s against {one['worker_cpu_s']:.1f} (the second worker's start "
                     f"{local['worker_cpu_s'] - one['worker_cpu_s']:.1f} s); ")
        print(line + f"Ray: wall {ray['wall_s'] / local['wall_s']:.2f}x, workers' CPU "
              f"{ray['worker_cpu_s'] / local['worker_cpu_s']:.2f}x of the local pool's")
    # Real motion's cost per frame beside the sample's: each is one build with one worker, so its worker CPU less
    # the fitted start is its motion's cost.
    costs = {"sample": wb} | {k: (r["worker_cpu_s"] - wa) / r["frames"] for k, r in real.items()
                              if r["worker_cpu_s"] > 1.5 * wa}  # else too short to tell from the start
    # The driver's own CPU (discovery, job, assembly, manifest) is not parallel; a slope within noise of zero (or
    # below it) is taken as zero: its growth is then not measured at these sizes.
    serial = da + max(db, 0.0) * BEAT2_FRAMES
    per_worker = BEAT2_FRAMES / PROJECTED_WORKERS
    projected = {k: serial + wa + c * per_worker for k, c in costs.items()}
    print(f"  full BEAT2 ({BEAT2_FRAMES / 1e6:.1f} M frames) on {PROJECTED_WORKERS} workers: "
          + ", ".join(f"{projected[k] / 60:.0f} min at the cost per frame of the {k}" for k in costs))
    print(f"  assumptions: {PROJECTED_WORKERS} dedicated cores as fast as this machine's (CPU seconds, so the load "
          f"of the shared machine is left out, though its contention still inflates them); each worker starts once "
          f"({wa:.0f} s) and then costs its motion's CPU per frame (frames per CPU s: "
          + ", ".join(f"{k} {1 / c:.0f}" for k, c in costs.items())
          + f"); the driver's CPU grows as fitted ({serial / 60:.1f} min for BEAT2"
          + ("" if db > 0 else ": it did not grow measurably here, so the assembly's growth is left out")
          + ") and does not overlap the workers; "
          "the takes spread evenly over the workers; no shared resource (memory bandwidth, disk) slows 8 workers")
    budget = TARGET_S - serial - wa
    if budget > 0:
        needed = per_worker / budget
        print(f"  <= {TARGET_S // 60} min needs {needed:.0f} frames per CPU s per worker after its start; measured "
              + ", ".join(f"{k} {1 / c:.0f} ({needed * c:.2f}x short)" if needed * c > 1 else
                          f"{k} {1 / c:.0f} (enough)" for k, c in costs.items()))
    else:
        print(f"  <= {TARGET_S // 60} min cannot be reached: the driver's serial part and a worker's start take "
              f"{(serial + wa) / 60:.0f} min")
    top = single[largest]
    per_hour = {k: top[k] / top["kept_hours"] for k in ("shards_bytes", "cache_bytes", "statistics_bytes")}
    kept_fraction = real["real BEAT2 take"]["kept"] / max(1, real["real BEAT2 take"]["clips"])
    kept_hours = BEAT2_HOURS * kept_fraction
    print(f"  disk for full BEAT2 ({BEAT2_HOURS:.0f} h, {kept_fraction:.0%} kept as on the real take: {kept_hours:.0f} "
          f"h kept): shards {per_hour['shards_bytes'] * kept_hours / 2**30:.1f} GiB, cache "
          f"{per_hour['cache_bytes'] * kept_hours / 2**30:.1f} GiB (it also holds the dropped clips), statistics "
          f"{per_hour['statistics_bytes'] * kept_hours / MB:.0f} MB")

if __name__ == "__main__":
    main()
