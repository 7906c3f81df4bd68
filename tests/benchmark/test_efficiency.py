import sys

import numpy as np
import pytest

from benchmark.efficiency import count_output_frames, timed_run

CHILD = """
import sys, time, numpy as np
from pathlib import Path
block = np.ones(200 * 2**20 // 8)  # 200 MiB, touched
time.sleep(0.4)
out = Path(sys.argv[1]) / "motions" / "clip-000000"
out.mkdir(parents=True)
for k in range(2):
    np.save(out / f"{k}.npy", np.zeros((75, 39)))
"""


def test_timed_run_counts_frames_and_sees_the_memory(tmp_path):
    run = timed_run([sys.executable, "-c", CHILD, str(tmp_path)], tmp_path)
    assert run.returncode == 0 and run.output_frames == 150
    assert run.ms_per_frame == pytest.approx(1e3 * run.seconds / 150)
    assert run.seconds >= 0.4 and run.samples > 5
    assert run.peak_tree_rss_mib > 180  # the child's 200 MiB block
    # The system-wide view is shared with every other process (one freeing memory can hide the child's block on a
    # busy machine, measured), so only the process tree's RSS above is checked for the block.
    assert run.peak_used_increase_mib >= 0.0 and run.baseline_used_mib > 0.0


GRANDCHILD = f"""
import subprocess, sys
subprocess.run([sys.executable, "-c", {CHILD!r}, sys.argv[1]], check=True)
"""


def test_a_grandchilds_memory_is_seen_once_the_tree_is_listed_again(tmp_path):
    run = timed_run([sys.executable, "-c", GRANDCHILD, str(tmp_path)], tmp_path)
    assert run.returncode == 0 and run.output_frames == 150
    assert run.peak_tree_rss_mib > 180  # the grandchild's 200 MiB block, held 0.4 s > tree_refresh_s
    assert run.config.tree_refresh_s < 0.4 and 0.0 <= run.harness_cpu_seconds < run.seconds


def test_count_output_frames_reads_headers_only(tmp_path):
    folder = tmp_path / "motions" / "a"
    folder.mkdir(parents=True)
    np.save(folder / "0.npy", np.zeros((12, 36)))
    np.savez(folder / "1.npz", poses=np.zeros((7, 165)))
    assert count_output_frames(tmp_path) == 19


def test_timed_run_command(tmp_path, capsys):
    import json

    from beat2g1.cli import main

    code = main(["timed-run", "--output", str(tmp_path), "--json", str(tmp_path / "t.json"), "--",
                 sys.executable, "-c", CHILD, str(tmp_path)])
    assert code == 0 and "150 output frames" in capsys.readouterr().out
    assert json.loads((tmp_path / "t.json").read_text())["output_frames"] == 150
