"""Efficiency as the paper defines it: end-to-end time per output frame and peak RAM increase.

``timed_run`` launches the method's own command (reading the input audio and transcripts, encoding,
generating, any motion mapping, writing the robot-motion references), samples memory while it runs and
counts the frames it wrote:

* **ms/frame** = wall time from launch to exit / total output frames (every sample of every clip);
* **peak RAM delta** = max over the run of the system's used memory minus its idle value just before
  the launch (the paper's "pre-load idle baseline"); the process tree's own peak RSS is recorded too, as
  a measure that other programs on the machine cannot disturb.

Sampling every ``sample_interval_s`` can miss a peak shorter than the interval; the interval is
recorded with the result. The tree's members are re-listed every ``tree_refresh_s`` only: listing them scans
every process on the machine (3.4 ms here), which at every 10 ms sample made the harness itself use a quarter of
a core beside the method it measured (version 1; 7 % now, ``perf/efficiency.py``). Between listings the known
members' RSS is read (0.04 ms each). ``harness_cpu_seconds`` records what the measuring itself cost.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import psutil

MIB = 2**20


@dataclass(frozen=True)
class EfficiencyConfig:
    version: int = 2
    sample_interval_s: float = 0.01
    tree_refresh_s: float = 0.25  # how often the process tree is re-listed (a scan of every process)
    idle_s: float = 0.5  # idle sampling before the launch, for the baseline


@dataclass(frozen=True)
class TimedRun:
    """One timed command (seconds, frames, MiB)."""

    command: tuple[str, ...]
    returncode: int
    seconds: float
    output_frames: int
    ms_per_frame: float
    baseline_used_mib: float
    peak_used_increase_mib: float
    peak_tree_rss_mib: float
    samples: int
    harness_cpu_seconds: float  # the measuring process's own CPU time while the command ran
    config: EfficiencyConfig

    def to_dict(self) -> dict:
        return asdict(self)


def count_output_frames(folder: str | Path) -> int:
    """Total frames of every ``motions/<clip>/<k>.npy`` (or ``.npz`` ``poses``) under a submission folder;
    only array headers are read (memory-mapped), never pickles."""
    total = 0
    for path in sorted(Path(folder).glob("motions/*/*.npy")):
        total += int(np.load(path, mmap_mode="r", allow_pickle=False).shape[0])
    for path in sorted(Path(folder).glob("motions/*/*.npz")):
        with np.load(path, allow_pickle=False) as data:
            total += int(data["poses"].shape[0])
    return total


def _tree(process: psutil.Process) -> list[psutil.Process]:
    try:
        return [process, *process.children(recursive=True)]
    except psutil.NoSuchProcess:
        return [process]


def _rss(members: Sequence[psutil.Process]) -> int:
    rss = 0
    for member in members:
        try:
            rss += member.memory_info().rss
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return rss


def timed_run(command: Sequence[str], output: str | Path, config: EfficiencyConfig = EfficiencyConfig()) -> TimedRun:
    """Run ``command`` to completion and measure it (module docstring); ``output`` is the submission
    folder it writes, whose frames are counted afterwards."""
    idle = []
    end = time.perf_counter() + config.idle_s
    while time.perf_counter() < end:
        idle.append(psutil.virtual_memory().used)
        time.sleep(config.sample_interval_s)
    baseline = float(np.median(idle))
    cpu_before = time.process_time()
    start = time.perf_counter()
    child = subprocess.Popen(list(command))
    process = psutil.Process(child.pid)
    members, listed = [process], start
    peak_used, peak_rss, samples = baseline, 0, 0
    while child.poll() is None:
        now = time.perf_counter()
        if now - listed >= config.tree_refresh_s:
            members, listed = _tree(process), now
        peak_used = max(peak_used, psutil.virtual_memory().used)
        peak_rss = max(peak_rss, _rss(members))
        samples += 1
        time.sleep(config.sample_interval_s)
    seconds = time.perf_counter() - start
    harness_cpu = time.process_time() - cpu_before
    frames = count_output_frames(output)
    return TimedRun(
        command=tuple(command), returncode=child.returncode, seconds=seconds, output_frames=frames,
        ms_per_frame=1e3 * seconds / frames if frames else float("nan"),
        baseline_used_mib=baseline / MIB, peak_used_increase_mib=max(0.0, peak_used - baseline) / MIB,
        peak_tree_rss_mib=peak_rss / MIB, samples=samples, harness_cpu_seconds=harness_cpu, config=config,
    )
