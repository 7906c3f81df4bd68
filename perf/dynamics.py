"""Speed of the physical-feasibility statistics (issue 16's figures), on one pinned core, in one run.

Usage: python perf/dynamics.py [--pairs 1] [--repeats 5] [--json OUT]

Builds the sample corpus (``beat2g1.sample``) ``--pairs`` times twice into fresh folders, interleaved
(off, on, then on, off, ...): once with the ``balance`` and ``torque`` filters taken out of this
process's filter registry (the build runs in this process: ``workers=1``) and once with every filter.
Prints each build's wall time and its stage seconds (``run_report.json``'s ``stages``), the ratio
on / off (figure: <= 1.25), and the statistics stage's extra seconds as a share of the build without
(the retarget stage's own run-to-run spread on a loaded machine is larger than the whole difference).

Then, on the kept clips of the last full build and on the real motion ``tests/data/real/phuma_kick.npy``
(PHUMA, retarget with the stand-in body model), the throughput in frames/s (best of ``--repeats``, interleaved):

  * ``balance``: the filter's statistics (``physical_series(..., torques=False)`` and the clip summary)
    (figure: >= 20,000 frames/s);
  * ``torque``: the filter's statistics (series with the contact-wrench QP and torques) (>= 3,000 frames/s);
  * both series alone, computing their forward kinematics or given the clip's (``poses=``, the
    forward kinematics every filter shares, computed outside the timings);

and the real motion's balance and torque statistics.  The machine's load average is printed with the
figures: the perf scripts of other users of the machine share its cores.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: small matmuls must not fan out to BLAS threads

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from pathlib import Path  # noqa: E402

from beat2g1.dataset import open_dataset  # noqa: E402
from beat2g1.dynamics import physical_series  # noqa: E402
from beat2g1.motion import RobotMotion  # noqa: E402
from beat2g1.pipeline import Beat2Source, build  # noqa: E402
from beat2g1.retarget import Retargeter  # noqa: E402
from beat2g1.robot import load_g1  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus  # noqa: E402
from beat2g1.smplx import load_body_model, load_params  # noqa: E402
from beat2g1.timing import best_of, pin_to_one_core  # noqa: E402
from filters import ClipKinematics, default_config, registry  # noqa: E402

PHYSICAL = ("balance", "torque")
REAL = Path(__file__).resolve().parents[1] / "tests" / "data" / "real" / "phuma_kick.npy"


@contextlib.contextmanager
def without_filters(names: tuple[str, ...]) -> Iterator[None]:
    """Take built-in filters out of this process's registry for the block (``registry.unregister`` refuses
    built-ins, so this reaches into the registry; the configuration then has no tables for them)."""
    registry.registered()
    saved = dict(registry._REGISTRY)
    with registry._LOCK:
        for name in names:
            registry._REGISTRY.pop(name)
    try:
        yield
    finally:
        with registry._LOCK:
            registry._REGISTRY.clear()
            registry._REGISTRY.update(saved)


def timed_build(root: Path, out: Path, body: Path) -> dict:
    start = time.perf_counter()
    report = build(Beat2Source(root), out, str(body), workers=1, progress=False)
    seconds = time.perf_counter() - start
    stages = {name: tally["seconds"] for name, tally in report.stages.items()}
    return {"seconds": seconds, "stages": stages, "clips": report.clips, "kept": report.kept}


def builds(tmp: Path, pairs: int) -> tuple[list[dict], Path, Path]:
    root = write_sample_corpus(tmp / "sample")
    body = tmp / "sample" / BODY_MODEL_FILE
    rows, last = [], None
    for pair in range(pairs):
        for on in (False, True) if pair % 2 == 0 else (True, False):  # the first build pays one-time loads
            out = tmp / f"build-{pair}-{'on' if on else 'off'}"
            with contextlib.nullcontext() if on else without_filters(PHYSICAL):
                row = timed_build(root, out, body)
            rows.append(row | {"filters": "all" if on else "without balance, torque"})
            print(f"build {pair} {'on ' if on else 'off'}: {row['seconds']:6.1f} s  stages " +
                  ", ".join(f"{k} {v:.1f} s" for k, v in row["stages"].items()) +
                  f"  ({row['clips']} clips, {row['kept']} kept)  load {os.getloadavg()[0]:.1f}", flush=True)
            last = out if on else last
    return rows, last, body


def clips_of(dataset_dir: Path, body: Path, robot) -> dict[str, list[ClipKinematics]]:
    dataset = open_dataset(dataset_dir)
    sample = [ClipKinematics.from_motion(RobotMotion.from_qpos(c.qpos, c.fps), c.qpos.shape[0] / c.fps, robot)
              for c in dataset]
    kick = Retargeter(load_body_model(body), robot=robot)(load_params(REAL)[0]).motion
    return {"sample dataset (kept clips)": sample, "phuma_kick (retargeted)": [
        ClipKinematics.from_motion(kick, kick.duration, robot)]}


def throughput(groups: dict[str, list[ClipKinematics]], repeats: int) -> dict[str, dict[str, float]]:
    config = default_config()
    balance, torque = registry.get("balance"), registry.get("torque")
    out: dict[str, dict[str, float]] = {}
    for group, clips in groups.items():
        frames = sum(c.num_frames for c in clips)
        runs = {
            "balance statistics": lambda clips=clips: [balance.statistics(c, config.section("balance")) for c in clips],
            "torque statistics": lambda clips=clips: [torque.statistics(c, config.section("torque")) for c in clips],
            "series, torques=False": lambda clips=clips: [physical_series(c.motion, robot=c.robot, torques=False)
                                                           for c in clips],
            "series, torques=True": lambda clips=clips: [physical_series(c.motion, robot=c.robot, torques=True)
                                                          for c in clips],
            "series, torques=False, clip's fk": lambda clips=clips: [
                physical_series(c.motion, robot=c.robot, torques=False, poses=c.poses) for c in clips],
            "series, torques=True, clip's fk": lambda clips=clips: [
                physical_series(c.motion, robot=c.robot, torques=True, poses=c.poses) for c in clips],
        }
        best = dict.fromkeys(runs, float("inf"))
        for _ in range(repeats):  # interleaved, so that a change in the machine's load hits every figure alike
            for name, run in runs.items():
                best[name] = min(best[name], best_of(1, run))
        out[group] = {"frames": frames, "clips": len(clips)} | {name: frames / best[name] for name in runs}
        out[group]["load average"] = os.getloadavg()[0]
        print(f"{group}: {len(clips)} clips, {frames} frames, load {out[group]['load average']:.1f}")
        for name in runs:
            print(f"  {name:34s} {out[group][name]:9,.0f} frames/s")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=1, help="off/on build pairs (interleaved)")
    parser.add_argument("--repeats", type=int, default=5, help="best of this many timings per statistic")
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args()
    pin_to_one_core()
    robot = load_g1()
    print(f"one core (cpu {sorted(os.sched_getaffinity(0))}), {os.cpu_count()} cpus, "
          f"load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        rows, last, body = builds(Path(tmp), args.pairs)
        groups = clips_of(last, body, robot)
        figures = throughput(groups, args.repeats)
        config = default_config()
        kick = groups["phuma_kick (retargeted)"][0]
        real = {name: registry.get(name).statistics(kick, config.section(name)) for name in PHYSICAL}
    off = [r["seconds"] for r in rows if r["filters"] != "all"]
    on = [r["seconds"] for r in rows if r["filters"] == "all"]
    ratios = [b / a for a, b in zip(off, on, strict=True)]
    print(f"build with balance + torque / without: {', '.join(f'{r:.3f}' for r in ratios)} (figure <= 1.25)")
    stats_off = [r["stages"]["statistics"] for r in rows if r["filters"] != "all"]
    stats_on = [r["stages"]["statistics"] for r in rows if r["filters"] == "all"]
    added = [(b - a) / total for a, b, total in zip(stats_off, stats_on, off, strict=True)]
    pairs = zip(stats_off, stats_on, added, strict=True)
    print("statistics stage with / without balance + torque: " +
          ", ".join(f"{b:.1f} / {a:.1f} s ({d:+.1%} of the build without)" for a, b, d in pairs))
    for name, stats in real.items():
        print(f"phuma_kick {name}: " + ", ".join(f"{k.split('.', 1)[1]} {v:.4g}" if isinstance(v, float)
                                                   else f"{k.split('.', 1)[1]} {v}" for k, v in stats.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"builds": rows, "build_ratio": ratios, "statistics_added": added,
                                               "throughput": figures,
                                               "phuma_kick": real}, indent=1) + "\n")


if __name__ == "__main__":
    main()
