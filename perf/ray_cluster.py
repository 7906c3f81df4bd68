"""Ray on more than one node: a two-node cluster builds the local pool's bytes, and survives a node killed mid-build.

Usage: python perf/ray_cluster.py [--work DIR] [--hours H] [--kill-after CLIPS] [--keep-logs]

1. Generates the sample corpus (``beat2g1 sample``: its default size, or ``--hours H``).
2. Builds it with the local pool (2 workers): the reference.
3. Starts a two-node Ray cluster on this machine, each node with one CPU, its own temporary folder and ports: the
   head (``ray start --head --port P``) and one more node (``ray start --address HEAD:P``), both from the venv's
   ``bin`` and from a folder of their own, so their workers run in another folder than the driver (the build is
   given relative paths, as a user would type them).
4. Builds with ``beat2g1 build --executor ray --address HEAD:P`` into a fresh folder and compares manifest.json,
   the shards and statistics.parquet (sha256) with the reference.
5. Builds again into a fresh folder (its own cache, so every stage runs again) and SIGKILLs the second node -- its
   raylet, the workers and agents under it, its log monitor, by pid -- once ``--kill-after`` clips are retargeted
   and a task runs on it; the build must finish with the reference's bytes and quarantine nothing at stage
   ``executor``.  Printed: the pids killed, the worker that was running a take there, how long the cluster took to
   drop to one CPU, the reruns in the driver's Ray log, and what the rerun takes found in the cache (the entries the
   lost try had published) or left in it (the hidden folder of the entry it was writing).
6. On the cluster left (the head): a task whose worker dies on every try comes back as ``Unfinished``
   (``WorkerDied``) after :data:`~beat2g1.pipeline.executors.RAY_MAX_RETRIES` reruns, the others as results.

The cluster is stopped at the end whatever happens, by the pids of its processes (each names its node's temporary
folder, or descends from one that does): ``ray stop --force`` would stop every Ray process of this machine, other
people's too.  Wall times are printed with the load average: this machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import psutil
import ray
from scale import _digests

from beat2g1.pipeline.executors import RAY_MAX_RETRIES, RayCluster
from beat2g1.pool import Unfinished

BIN = Path(sys.executable).parent
ENV = os.environ | {"RAY_USAGE_STATS_ENABLED": "0"}  # offline: no usage report
BUILD_TIMEOUT_S = 1800
POLL_S = 0.25
BUSY_CPU_S = 0.05  # CPU seconds a worker running a take gains in POLL_S; an idle one gains next to none


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


class Node:
    """One ``ray start`` node of this machine, known by its temporary folder (every process it starts either names
    the folder on its command line or descends from one that does)."""

    def __init__(self, temp_dir: Path):
        self.temp_dir = temp_dir

    def start(self, cwd: Path, *options: str) -> None:
        command = [str(BIN / "ray"), "start", "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
                   "--temp-dir", str(self.temp_dir), "--disable-usage-stats",
                   "--dashboard-agent-listen-port", str(_free_port()), *options]
        started = subprocess.run(command, cwd=cwd, env=ENV, capture_output=True, text=True)
        if started.returncode:
            raise RuntimeError(f"{' '.join(command)} exited {started.returncode}:\n{started.stderr[-3000:]}")

    def processes(self) -> list[psutil.Process]:
        roots = [p for p in psutil.process_iter(["cmdline"])
                 if any(str(self.temp_dir) in arg for arg in p.info["cmdline"] or ())]
        found = {p.pid: p for p in roots}
        for root in roots:
            try:
                found |= {child.pid: child for child in root.children(recursive=True)}
            except psutil.Error:
                pass
        return list(found.values())

    def task_cpu(self) -> dict[int, float]:
        """CPU seconds of each of this node's workers titled with our task (``ray::_apply``), by pid: the title
        may outlast the task (2 of 5 kills on the title alone found nothing to rerun), so only a rising figure says
        the worker is running one."""
        found = {}
        for p in self.processes():
            try:
                if p.cmdline()[:1] == ["ray::_apply"]:
                    times = p.cpu_times()
                    found[p.pid] = times.user + times.system
            except psutil.Error:
                pass
        return found

    def kill(self) -> list[str]:
        """SIGKILL every process of the node; ``"pid name"`` of each."""
        killed = []
        for p in self.processes():
            try:
                name = p.name()
                p.kill()
                killed.append(f"{p.pid} {name}")
            except psutil.Error:
                pass
        return killed

    def stop(self) -> None:
        """SIGTERM every process of the node, SIGKILL what is left after 10 s."""
        processes = self.processes()
        for p in processes:
            try:
                p.terminate()
            except psutil.Error:
                pass
        _, alive = psutil.wait_procs(processes, timeout=10)
        for p in alive:
            try:
                p.kill()
            except psutil.Error:
                pass


def build(work: Path, out: str, *options: str, during: Callable[[subprocess.Popen], None] | None = None) -> dict:
    """``beat2g1 build`` of the corpus into ``work/out`` with relative paths from ``work``; its wall time, output,
    figures and pid.  ``during(process)`` runs while it builds."""
    command = [sys.executable, "-m", "beat2g1", "build", "--beat2", "sample", "--out", out,
               "--body-model", "sample/standin_body_model.npz", "--quiet", *options]
    start = time.perf_counter()
    with open(work / f"{out}.log", "w") as log:
        process = subprocess.Popen(command, cwd=work, env=ENV, stdout=log, stderr=subprocess.STDOUT, text=True)
        if during is not None:
            during(process)
        code = process.wait(BUILD_TIMEOUT_S)
    wall = time.perf_counter() - start
    text = (work / f"{out}.log").read_text()
    if code:
        sys.exit(f"{' '.join(command)} exited {code}:\n{text[-4000:]}")
    report = json.loads((work / out / "run_report.json").read_text())
    return {"wall_s": wall, "digests": _digests(work / out), "report": report, "log": text, "pid": process.pid}


def retries(node: Node, driver_pid: int) -> dict[str, int]:
    """Reruns of each task of the driver ``driver_pid`` (task id -> reruns), from the log its Ray core worker
    keeps on ``node`` (``task_manager.cc``: "task ID retries left: N", once per rerun; each line is written twice)."""
    left: dict[str, set[int]] = {}
    for log in node.temp_dir.glob(f"session_*/logs/python-core-driver-*_{driver_pid}.log"):
        for task, count in re.findall(r"task (\w+) retries left: (\d+)", log.read_text(errors="replace")):
            left.setdefault(task, set()).add(int(count))
    return {task: len(counts) for task, counts in left.items()}


def retarget_entries(out: Path) -> int:
    """Published retarget entries (an entry being written is a hidden ``.<key>.tmp`` folder)."""
    return sum(1 for p in (out / "cache" / "retarget").glob("*/*") if not p.name.startswith("."))


def _square_or_die(item: object) -> object:
    if item == "die":
        os._exit(3)  # on every try: its worker crashes
    return item * item


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", default=None, help="folder for the corpus and the builds (default: a new one)")
    parser.add_argument("--hours", type=float, default=None, help="beat2g1 sample --hours H (default: its size)")
    parser.add_argument("--kill-after", type=int, default=10, help="retargeted clips before the node is killed")
    parser.add_argument("--keep-logs", action="store_true", help="keep the nodes' temporary folders (Ray's logs)")
    args = parser.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="beat2g1-perf-ray-")).absolute()
    work.mkdir(parents=True, exist_ok=True)
    nodes_dir = work / "nodes"  # where the nodes are started: their workers' folder, not the driver's
    nodes_dir.mkdir(exist_ok=True)
    began = time.perf_counter()
    print(f"work folder {work}; {os.cpu_count()} CPUs; {_load()}; uptime: "
          f"{subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")

    start = time.perf_counter()
    sizing = ["--hours", str(args.hours)] if args.hours else []
    subprocess.run([sys.executable, "-m", "beat2g1", "sample", "--out", "sample", *sizing], cwd=work, check=True,
                   capture_output=True)
    print(f"1. sample corpus: {time.perf_counter() - start:.1f} s")

    pool = build(work, "pool", "--workers", "2")
    print(f"2. local pool, 2 workers: {pool['wall_s']:.1f} s ({_load()})")

    checks: dict[str, bool] = {}
    temp = Path(tempfile.mkdtemp(prefix="b2g1ray-"))  # short: Ray's socket paths live under it
    head, second = Node(temp / "head"), Node(temp / "node2")
    port = _free_port()
    address = f"127.0.0.1:{port}"
    try:
        start = time.perf_counter()
        head.start(nodes_dir, "--head", "--port", str(port), "--include-dashboard", "false",
                   "--dashboard-port", str(_free_port()))
        second.start(nodes_dir, "--address", address)
        print(f"3. two-node cluster at {address} (1 CPU each, started from {nodes_dir}): "
              f"{time.perf_counter() - start:.1f} s; head {len(head.processes())} processes, second node "
              f"{len(second.processes())}")

        clustered = build(work, "ray", "--executor", "ray", "--address", address)
        checks["two nodes, same bytes"] = clustered["digests"] == pool["digests"]
        print(f"4. Ray, two nodes: {clustered['wall_s']:.1f} s ({_load()}); manifest, shards and statistics "
              f"byte-identical to the pool's: {checks['two nodes, same bytes']}")

        ray.init(address=address, log_to_driver=False, configure_logging=False)  # to watch the CPUs; step 6
        seen: dict = {}

        def kill_second_node(process: subprocess.Popen) -> None:
            out, cpu = work / "ray-killed", {}
            while process.poll() is None:
                now = second.task_cpu()
                running = [pid for pid, seconds in now.items() if seconds - cpu.get(pid, seconds) >= BUSY_CPU_S]
                if retarget_entries(out) >= args.kill_after and running:
                    break
                cpu = now
                time.sleep(POLL_S)
            if process.poll() is not None:
                return
            seen.update(entries=retarget_entries(out), running=running, killed=second.kill(),
                        at=time.perf_counter())
            while ray.cluster_resources().get("CPU", 0) > 1 and time.perf_counter() - seen["at"] < 300:
                time.sleep(0.5)
            seen["cpus_after_s"] = time.perf_counter() - seen["at"]
            seen["cpus"] = ray.cluster_resources().get("CPU", 0)

        killed = build(work, "ray-killed", "--executor", "ray", "--address", address, during=kill_second_node)
        checks["node killed"] = bool(seen)
        if not seen:
            print("5. the build finished before the second node could be killed: lower --kill-after")
        else:
            report = killed["report"]
            executor = [q for q in report["quarantined"] if q["stage"] == "executor"]
            checks["node killed, same bytes, nothing quarantined"] = (killed["digests"] == pool["digests"]
                                                                      and not executor)
            cached = {name: stage["cached"] for name, stage in report["stages"].items()}
            hidden = sum(1 for _ in (work / "ray-killed" / "cache").glob("*/*/.*.tmp"))
            reruns = retries(head, killed["pid"])
            print(f"5. Ray, second node SIGKILLed after {seen['entries']} retargeted clips, while its worker(s) "
                  f"{seen['running']} ran a take: {killed['wall_s']:.1f} s ({_load()})\n"
                  f"   killed: {', '.join(seen['killed'])}\n"
                  f"   the cluster dropped to {seen['cpus']:g} CPU {seen['cpus_after_s']:.1f} s after the kill; "
                  f"Ray reran {len(reruns)} task(s), {sum(reruns.values())} time(s) in all (the driver's Ray log)"
                  + ("" if reruns else ": the worker was between takes after all") +
                  f"; in a fresh cache the build found {cached} entries cached (published by the lost try) and "
                  f"{hidden} hidden unfinished entry folder(s); quarantined at stage executor: {len(executor)}\n"
                  f"   manifest, shards and statistics byte-identical to the pool's: "
                  f"{killed['digests'] == pool['digests']}")

        start = time.perf_counter()
        results = list(RayCluster().map(_square_or_die, [2, "die", 3]))
        finished = sorted(r for r in results if not isinstance(r, Unfinished))
        unfinished = [r for r in results if isinstance(r, Unfinished)]
        checks["dying task unfinished"] = finished == [4, 9] and [(u.item, u.error_type) for u in unfinished] == [
            ("die", "WorkerDied")]
        print(f"6. a task whose worker dies on every try (max_retries {RAY_MAX_RETRIES}), on the head alone: "
              f"{time.perf_counter() - start:.1f} s; results {finished}; "
              + "; ".join(f"{u.item!r}: {u.error_type}: {u.message}" for u in unfinished))
        ray.shutdown()
    finally:
        for node in (second, head):
            node.stop()
        left = len(head.processes()) + len(second.processes())
        if args.keep_logs:
            print(f"Ray's logs: {temp}")
        else:
            shutil.rmtree(temp, ignore_errors=True)
        print(f"cluster stopped ({left} of its processes left)")
    print(f"total {time.perf_counter() - began:.0f} s; {_load()}; checks: "
          + ", ".join(f"{name} {ok}" for name, ok in checks.items()))
    if not all(checks.values()):
        sys.exit(1)


if __name__ == "__main__":
    main()
