"""Rehearse the full rebuild: the whole main job on about H hours of sample motion, each step as a user runs it.

Usage: python perf/rehearsal.py --hours H [--workers N] [--executor local|ray] --out DIR
                                [--sgdit-minutes M] [--fgd-epochs N] [--samples S] [--render-clips K]
       python perf/rehearsal.py --fit DIR [DIR ...]

Every step is the ``beat2g1`` command in its own process, in ``DIR``: ``sample --hours H``, ``build`` (the sample's
broken files are quarantined there, counted), ``verify``, ``ablate`` (the example grid), ``fgd-train``,
``baselines`` (the reference rows, scored), ``sgdit train`` (time-boxed by ``--sgdit-minutes``), ``sgdit predict``
of the val split (``--samples`` per input), ``score`` of it (with MM), ``leaderboard build``, ``export`` (mjlab, the
val split) and ``render`` (the first ``--render-clips`` val clips, 3 s each).  Per step it measures
wall time, CPU seconds of the step's whole process tree (``RUSAGE_CHILDREN``), the peak RSS of the command's
process and of each of its worker processes (sampled every 0.25 s, ``perf/scale.py``'s sampler), the bytes it wrote
and all of it per hour of motion, and writes ``DIR/rehearsal.json`` with the machine, load average, versions and a
``projection`` of each step to BEAT2's 60 hours on 8 and 64 cores, every assumption stated beside it: each step
declares what its cost grows with (:data:`SCALES`: the hours of motion, the val split's hours, or nothing for a
bounded or time-boxed step) and how many processes it can use (:class:`Step`).  A step that exits non-zero stops
the rehearsal (its output tail is in ``DIR/logs/``).

The record also holds what the build did with the sample's bad input (:func:`account`): every quarantined item with
its reason, per kind of broken take (``beat2g1_sample.json``'s ``broken`` records) how many were expected and how
many were quarantined with their expected error, and any take that was lost.  A broken take not quarantined with
its expected error, a take lost, or a quarantined item of a take that is not broken makes the rehearsal exit 1, after
writing the record.

``--fit`` reads several runs' ``rehearsal.json`` (different ``--hours``) and fits each step's growth: the exponent k
of time = a x^k, and the line start-up + x * cost per hour that the projection to BEAT2 uses (:func:`fit`, written
to ``fit.json`` in the largest run's folder).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scale import MB, _du, _RssSampler

import beat2g1
import beat2g1.beat2
from benchmark.baselines.simple import REFERENCE_ROWS

ROOT = Path(__file__).resolve().parents[1]
BEAT2_HOURS = 60.0
#: ECHO-G's validation share: 3,242 of its 22,192 clips (paper, "Dataset": three held-out English speakers).
BEAT2_VAL_SHARE = 3242 / 22192
PROJECTED_CORES = (8, 64)
#: Parallel efficiency assumed for the build on many cores: 2 local workers gave 1.51x one on this 2-core machine
#: (0.755 per worker, measured on the sample corpus; README "Scale").
BUILD_EFFICIENCY = 0.755
#: What a step's cost grows with: every hour of motion, the val split's hours, or nothing (a bounded or boxed step).
SCALES = ("hours", "val", "fixed")
#: The steps the projection's total covers: the main job, build through leaderboard (``sample`` stands in for the
#: user's BEAT2 download; export and render come after and are listed apart).
JOB = ("build", "verify", "ablate", "fgd-train", "baselines", "sgdit-train", "sgdit-predict", "score", "leaderboard")


@dataclass(frozen=True)
class Step:
    """One command of the main job: its name, ``beat2g1`` arguments, the folder it writes, what its cost grows
    with (:data:`SCALES`), and the most processes it runs on (None: as many as there are cores, e.g. one per take or
    clip; 1: one process, its wall time projected as it ran; more: its CPU projected over that many cores)."""

    name: str
    argv: tuple[str, ...]
    writes: str
    scales: str = "hours"
    processes: int | None = 1


def steps(args: argparse.Namespace, val_clips: list[str] | None = None) -> list[Step]:
    """The main job's commands in order (``val_clips``: the clips to render, known once the dataset is built)."""
    encoder = "dataset/fgd_encoder.safetensors"
    out = [
        Step("sample", ("sample", "--out", "corpus", "--hours", str(args.hours)), "corpus"),
        Step("build", ("build", "--beat2", "corpus", "--body-model", "corpus/standin_body_model.npz", "--out",
                       "dataset", "--workers", str(args.workers), "--executor", args.executor, "--quiet"),
             "dataset", processes=None),
        Step("verify", ("verify", "dataset"), "dataset"),
        Step("ablate", ("ablate", "--stats", "dataset/statistics.parquet", "--grid",
                        str(ROOT / "filters" / "example_grid.toml"), "--out", "ablation"), "ablation"),
        Step("fgd-train", ("fgd-train", "--dataset", "dataset", "--quiet",
                           *(("--epochs", str(args.fgd_epochs)) if args.fgd_epochs else ())), encoder,
             scales="fixed"),
        Step("baselines", ("baselines", "--dataset", "dataset", "--out", "submissions", "--results", "results",
                           "--previews", "0", "--workers", str(args.workers)), "results", scales="val",
             processes=len(REFERENCE_ROWS)),
        Step("sgdit-train", ("sgdit", "train", "--dataset", "dataset", "--out", "sgdit", "--time-box",
                             str(args.sgdit_minutes), "--quiet"), "sgdit", scales="fixed"),
        Step("sgdit-predict", ("sgdit", "predict", "--checkpoint", "sgdit", "--dataset", "dataset", "--split", "val",
                               "--samples", str(args.samples), "--out", "submissions/sgdit", "--workers",
                               str(args.workers), "--quiet"), "submissions/sgdit", scales="val", processes=None),
        Step("score", ("score", "submissions/sgdit", "--dataset", "dataset", "--encoder", encoder, "--out",
                       "results/sgdit.json", "--previews", "0"), "results/sgdit.json", scales="val"),
        Step("leaderboard", ("leaderboard", "build", "results", "--out", "site"), "site", scales="fixed"),
        Step("export", ("export", "dataset", "--format", "mjlab", "--split", "val", "--out", "export"), "export",
             scales="val"),
    ]
    if val_clips:
        out.append(Step("render", ("render", "dataset", "--clips", ",".join(val_clips), "--seconds", "3",
                                   "--out", "renders", "--quiet"), "renders", scales="fixed"))
    return out


def run_step(step: Step, work: Path) -> dict:
    """Run ``step`` in ``work``; its figures (module docstring).  Raises SystemExit when the command fails."""
    (work / "logs").mkdir(exist_ok=True)
    log = work / "logs" / f"{step.name}.log"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    with _RssSampler() as sampler, log.open("w") as handle:
        code = subprocess.call([sys.executable, "-m", "beat2g1", *step.argv], cwd=work, stdout=handle,
                               stderr=subprocess.STDOUT, env={**os.environ, "MUJOCO_GL": os.environ.get(
                                   "MUJOCO_GL", "egl")})
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if code != 0:
        tail = log.read_text(errors="replace").splitlines()[-20:]
        raise SystemExit(f"rehearsal: step {step.name} exited {code} (beat2g1 {' '.join(step.argv)}); "
                         f"the end of {log}:\n" + "\n".join(tail))
    driver = [rss for pid, rss in sampler.peaks.items() if sampler.kinds[pid] == "local"]
    workers = sorted((rss for pid, rss in sampler.peaks.items() if sampler.kinds[pid] != "local"), reverse=True)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    written = _du(work / step.writes) if (work / step.writes).is_dir() else (
        (work / step.writes).stat().st_size if (work / step.writes).exists() else 0)
    return {"command": "beat2g1 " + " ".join(step.argv), "scales": step.scales, "processes": step.processes,
            "wall_s": wall, "cpu_s": cpu,
            "driver_peak_rss_mb": max(driver, default=0) / MB,
            "worker_peak_rss_mb": [w / MB for w in workers[:16]], "workers_seen": len(workers),
            "bytes_written": written, "load_average": os.getloadavg()}


def beat2_sizes(kept_share: float) -> dict[str, float]:
    """What each of :data:`SCALES` is for BEAT2: its hours of motion, the hours of its val split (the motion kept
    as clips, ``kept_share`` of it as in the run projected from, times ECHO-G's val share), and 1."""
    return {"hours": BEAT2_HOURS, "val": BEAT2_HOURS * kept_share * BEAT2_VAL_SHARE, "fixed": 1.0}


def project(cost: dict[str, float], processes: int | None, cores: int) -> float:
    """Seconds of one step on ``cores`` from its projected ``{"wall_s", "cpu_s"}``: the CPU of a step on several
    processes spread over as many cores as it can use at :data:`BUILD_EFFICIENCY`, a one-process step's wall time."""
    used = cores if processes is None else min(cores, processes)
    return cost["cpu_s"] / (used * BUILD_EFFICIENCY) if used > 1 else cost["wall_s"]


def assumptions(workers: int, kept_share: float, how: str) -> list[str]:
    sizes = beat2_sizes(kept_share)
    return [
        how,
        f"BEAT2: {BEAT2_HOURS:g} h of motion; its val split {sizes['val']:.2f} h (the run's kept share "
        f"{kept_share:.3f} of the motion as clips, times ECHO-G's val share {BEAT2_VAL_SHARE:.4f} = 3,242 of 22,192 "
        "clips); steps on the val split (reference rows, SGDiT prediction, scoring, export) grow with it",
        "fgd-train trains a bounded number of windows (TrainingRecipe.max_windows), SGDiT training is time-boxed, "
        "the leaderboard and render do a fixed amount of work: projected as measured",
        f"a step on several processes (the build and SGDiT prediction: one take or clip each, as many as there are "
        f"cores; the reference rows: one row each, {len(REFERENCE_ROWS)}) has its CPU seconds spread over the cores "
        f"it can use at {BUILD_EFFICIENCY} of ideal (2 local workers gave 1.51x one here), the same on a pool or "
        "on Ray, with a core as fast as this machine's",
        "every other step runs in one process as here (its wall time): it does not use more cores",
        f"the total covers the main job, {JOB[0]} through {JOB[-1]}; export and render are listed apart",
        f"this run used {workers} build worker(s)",
    ]


def projection(figures: dict[str, dict], workers: int, sizes: dict[str, float], kept_share: float) -> dict:
    """Each step scaled linearly from this run's size (``sizes``: the run's value of each of :data:`SCALES`) to
    BEAT2's, on each of :data:`PROJECTED_CORES`; an upper bound, a step's start-up being scaled with it (``--fit``
    separates the two)."""
    target = beat2_sizes(kept_share)
    out: dict[str, dict] = {}
    for cores in PROJECTED_CORES:
        rows = {name: project({key: step[key] * target[step["scales"]] / sizes[step["scales"]]
                               for key in ("wall_s", "cpu_s")}, step["processes"], cores)
                for name, step in figures.items()}
        out[f"{cores}_cores"] = {"steps_s": rows, "total_s": sum(rows[name] for name in JOB if name in rows)}
    out["assumptions"] = assumptions(workers, kept_share, "every step grows linearly from this run's size (hours "
                                     "of motion or of the val split); --fit over several sizes separates start-up "
                                     "from the cost per hour")
    return out


def _val_clips(work: Path, count: int) -> list[str]:
    from beat2g1.dataset import open_dataset

    return [clip.clip_id for clip in list(open_dataset(work / "dataset").split("val"))[:count]]


def _take_of(entry: dict) -> str:
    """The take a ``run_report.json`` quarantine entry is about: its item is a take id (stages segment, executor), a
    clip id ``<take>-<start frame>`` (later stages, assemble), or at stage discover the file found, whose stem is the
    take id (BEAT2 pairs a take's files by stem)."""
    if entry["stage"] == "discover":
        return Path(entry["item"]).stem
    return entry["item"].split("-")[0]


def _is_a(error_type: str, expected: str) -> bool:
    """Whether the error class named ``error_type`` is ``expected`` or a subclass of it (:mod:`beat2g1.beat2`'s
    typed errors, e.g. NonFiniteFramesError is a MotionFileError)."""
    found, wanted = (getattr(beat2g1.beat2, name, None) for name in (error_type, expected))
    return isinstance(found, type) and isinstance(wanted, type) and issubclass(found, wanted)


def account(meta: dict, report: dict, built: set[str]) -> dict:
    """What the build did with every take of the sample (``meta``: ``beat2g1_sample.json``; ``report``: the
    build's ``run_report.json``; ``built``: the takes with clips in ``statistics.parquet``, kept or dropped):

    * ``quarantined``: item -> its take, stage, error type and reason (the error's message);
    * ``defects``: per kind of broken take (its ``what``), the file broken, the expected error, how many the
      sample holds (``expected``) and how many were quarantined with that error or a subclass (``quarantined``),
      and ``missed``: take -> what happened instead;
    * ``lost``: takes neither built nor quarantined nor broken (nothing should be);
    * ``unexpected``: quarantined items of takes that are not broken (clean takes or clips lost, with a reason).
    """
    quarantined = {q["item"]: {"take": _take_of(q), "stage": q["stage"], "error_type": q["error_type"],
                               "reason": q["message"]} for q in report["quarantined"]}
    by_take: dict[str, list[dict]] = {}
    for entry in quarantined.values():
        by_take.setdefault(entry["take"], []).append(entry)
    defects: dict[str, dict] = {}
    broken = {take["id"]: take["broken"] for take in meta["takes"] if "broken" in take}
    for take, record in broken.items():
        kind = defects.setdefault(record["what"], {"file": record["file"], "expected_error": record["expected_error"],
                                                  "expected": 0, "quarantined": 0, "missed": {}})
        kind["expected"] += 1
        entries = by_take.get(take, [])
        if any(_is_a(e["error_type"], record["expected_error"]) for e in entries):
            kind["quarantined"] += 1
        else:
            kind["missed"][take] = "; ".join(f"{e['error_type']} at {e['stage']}" for e in entries) or (
                "built" if take in built else "neither built nor quarantined")
    accounted = built | set(by_take) | set(broken)
    return {"quarantined": quarantined, "defects": defects,
            "lost": [take["id"] for take in meta["takes"] if take["id"] not in accounted],
            "unexpected": [item for item, entry in quarantined.items() if entry["take"] not in broken]}


def failures(record: dict) -> list[str]:
    """What went wrong with the bad input (:func:`account`), one line each; empty when nothing did."""
    lines = [f"{take} ({what}): expected {kind['expected_error']}, got {got}"
             for what, kind in record["defects"].items() for take, got in kind["missed"].items()]
    lines += [f"{take}: lost (no clip built, not quarantined)" for take in record["lost"]]
    lines += [f"{item}: quarantined but not a broken take ({record['quarantined'][item]['error_type']} at "
              f"{record['quarantined'][item]['stage']})" for item in record["unexpected"]]
    return lines


def _built_takes(dataset: Path) -> set[str]:
    """The takes with a clip (kept or dropped) in the dataset's ``statistics.parquet`` (clip id ``<take>-<frame>``)."""
    import pyarrow.parquet as pq

    path = dataset / "statistics.parquet"
    if not path.exists():
        return set()
    return {clip.split("-")[0] for clip in pq.read_table(path, columns=["clip_id"]).column("clip_id").to_pylist()}


def rehearse(args: argparse.Namespace) -> dict:
    work = Path(args.out)
    work.mkdir(parents=True, exist_ok=True)
    figures: dict[str, dict] = {}
    for step in steps(args):
        figures[step.name] = run_step(step, work)
        print(f"{step.name:14s} {figures[step.name]['wall_s']:8.1f} s wall {figures[step.name]['cpu_s']:8.1f} s CPU",
              flush=True)
    if args.render_clips:
        render = steps(args, _val_clips(work, args.render_clips))[-1]
        figures[render.name] = run_step(render, work)
        print(f"{render.name:14s} {figures[render.name]['wall_s']:8.1f} s wall", flush=True)
    kept_share, sizes = run_sizes(work)
    hours = sizes["hours"]
    for step in figures.values():
        step["per_hour"] = {key: step[key] / hours for key in ("wall_s", "cpu_s", "bytes_written")}
    report = json.loads((work / "dataset" / "run_report.json").read_text())
    meta = json.loads((work / "corpus" / "beat2g1_sample.json").read_text())
    record = {
        "hours_asked": args.hours, "hours_of_motion": hours, "kept_hours": kept_share * hours,
        "val_hours": sizes["val"], "workers": args.workers, "executor": args.executor,
        "machine": {"platform": platform.platform(), "python": platform.python_version(), "cpus": os.cpu_count(),
                    "load_average_end": os.getloadavg()},
        "versions": {"beat2g1": beat2g1.__version__, "numpy": np.__version__},
        "steps": figures,
        "wall_s": sum(s["wall_s"] for s in figures.values()),
        **account(meta, report, _built_takes(work / "dataset")),
        "projection": projection(figures, args.workers, sizes, kept_share),
    }
    (work / "rehearsal.json").write_text(json.dumps(record, indent=1))
    return record


def run_sizes(work: Path) -> tuple[float, dict[str, float]]:
    """``(kept share, sizes)`` of a rehearsal folder: the hours of sound motion the sample wrote (its broken takes
    left out), the val split's hours as built, and 1 (the value of each of :data:`SCALES`)."""
    meta = json.loads((work / "corpus" / "beat2g1_sample.json").read_text())
    hours = sum(t["frames"] for t in meta["takes"] if "broken" not in t) / 30.0 / 3600
    totals = json.loads((work / "dataset" / "manifest.json").read_text())["totals"]
    return totals["hours"] / hours, {"hours": hours, "val": totals["per_split"]["val"]["hours"], "fixed": 1.0}


def fit(folders: list[Path]) -> dict:
    """Each step's growth over several rehearsals (different ``--hours``) and the projection from it: per step, the
    exponent ``k`` of ``wall = a x^k`` (log-log least squares) and the straight line ``cost = start-up + x *
    per unit`` (least squares, wall and CPU; a slope below 0, start-up noise, is taken as 0 and the start-up as the
    mean) over its size ``x`` (:data:`SCALES`: hours of motion or of the val split; a fixed step's largest run is
    taken as it is), projected to BEAT2 on each of :data:`PROJECTED_CORES`.  Written to ``fit.json`` in the largest
    run's folder."""
    runs = sorted(((json.loads((Path(f) / "rehearsal.json").read_text()), *run_sizes(Path(f)), Path(f))
                   for f in folders), key=lambda run: run[2]["hours"])
    kept_share = runs[-1][1]
    target = beat2_sizes(kept_share)
    print("hours of motion: " + ", ".join(f"{r[2]['hours']:.3f}" for r in runs) + "; val split hours: "
          + ", ".join(f"{r[2]['val']:.3f}" for r in runs) + f"; BEAT2 val hours {target['val']:.2f}")
    declared = {step.name: step for step in steps(_parser().parse_args([]), ["clip"])}
    out: dict = {"runs": [str(r[3]) for r in runs], "steps": {}, "projection": {}}
    for name, step in declared.items():
        x = np.array([r[2][step.scales] for r in runs])
        cost = {key: np.array([r[0]["steps"][name][key] for r in runs]) for key in ("wall_s", "cpu_s")}
        k = float(np.polyfit(np.log(x), np.log(np.maximum(cost["wall_s"], 1e-3)), 1)[0]) if step.scales != "fixed" \
            else 0.0
        if step.scales == "fixed":
            line = {key: (float(values[-1]), 0.0) for key, values in cost.items()}
        else:
            line = {key: _line(x, values) for key, values in cost.items()}
        projected = {key: start + per_unit * target[step.scales] for key, (start, per_unit) in line.items()}
        out["steps"][name] = {"scales": step.scales, "processes": step.processes, "k": k,
                              "start_up_s": {key: v[0] for key, v in line.items()},
                              "per_unit_s": {key: v[1] for key, v in line.items()},
                              "per_hour_of_motion_wall_s": [float(w / r[2]["hours"])
                                                            for w, r in zip(cost["wall_s"], runs, strict=True)],
                              "projected": projected}
        print(f"  {name:14s} {step.scales:5s} k = {k:5.2f}  start-up {line['wall_s'][0]:7.1f} s  per "
              f"{'hour' if step.scales == 'hours' else 'val hour' if step.scales == 'val' else 'run'} "
              f"{line['wall_s'][1]:8.1f} s wall {line['cpu_s'][1]:8.1f} s CPU   wall s per hour of motion: "
              + ", ".join(f"{v:.0f}" for v in out["steps"][name]["per_hour_of_motion_wall_s"]))
    for cores in PROJECTED_CORES:
        rows = {name: project(step["projected"], step["processes"], cores) for name, step in out["steps"].items()}
        total = sum(rows[n] for n in JOB)
        out["projection"][f"{cores}_cores"] = {"steps_s": rows, "total_s": total}
        print(f"projected for {BEAT2_HOURS:g} h on {cores} cores: {total / 3600:.2f} h ("
              + ", ".join(f"{n} {rows[n] / 60:.0f} min" for n in JOB) + ")")
    out["projection"]["assumptions"] = assumptions(runs[-1][0]["workers"], kept_share, "each step's cost is its "
                                                   "start-up plus a cost per hour (of motion or of the val split), "
                                                   "fitted over the runs")
    (runs[-1][3] / "fit.json").write_text(json.dumps(out, indent=1))
    return out


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """``(start-up, slope)`` of the least-squares line through ``(x, y)``, the slope at least 0."""
    start, slope = (float(v) for v in np.polyfit(x, y, 1)[::-1])
    return (start, slope) if slope >= 0 else (float(np.mean(y)), 0.0)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=0.1)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--executor", default="local")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--sgdit-minutes", type=float, default=3.0, help="SGDiT's training time box (minutes)")
    parser.add_argument("--fgd-epochs", type=int, default=None, help="FGD encoder epochs (default: its recipe)")
    parser.add_argument("--samples", type=int, default=20, help="SGDiT samples per val input (MM needs 2 or more)")
    parser.add_argument("--render-clips", type=int, default=2)
    parser.add_argument("--fit", nargs="+", type=Path, metavar="DIR")
    return parser


def main() -> None:
    parser = _parser()
    args = parser.parse_args()
    if args.fit:
        fit(args.fit)
        return
    if args.out is None:
        parser.error("--out DIR is needed (or --fit DIR ...)")
    record = rehearse(args)
    print(f"\n{record['hours_of_motion']:.3f} h of motion, {record['wall_s']:.0f} s in all; quarantined "
          f"{len(record['quarantined'])}: " + ", ".join(f"{q['take']} ({q['error_type']} at {q['stage']})"
                                                        for q in record["quarantined"].values()))
    for what, kind in record["defects"].items():
        print(f"  {what}: {kind['quarantined']} of {kind['expected']} quarantined as {kind['expected_error']}")
    print(f"  lost: {len(record['lost'])}")
    for cores in PROJECTED_CORES:
        total = record["projection"][f"{cores}_cores"]["total_s"]
        print(f"projected for {BEAT2_HOURS:g} h on {cores} cores: {total / 3600:.2f} h "
              f"(build {record['projection'][f'{cores}_cores']['steps_s']['build'] / 3600:.2f} h)")
    print(f"wrote {args.out / 'rehearsal.json'}")
    wrong = failures(record)
    if wrong:
        raise SystemExit("rehearsal: the build mishandled bad input:\n  " + "\n  ".join(wrong))


if __name__ == "__main__":
    main()
