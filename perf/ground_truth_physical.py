"""The benchmark's ground-truth row, physically: ZMP out and Over limit of a dataset split's own clips.

Usage: python perf/ground_truth_physical.py DATASET [DATASET ...] [--split val]

For each dataset folder (``beat2g1 build``'s output) it prints the split's frame-weighted share of frames whose
ZMP is outside the support polygon and of frames with a joint over its motor's torque or speed limit, computed as
the benchmark scores its reference (``benchmark.scoring.metric_set``: :func:`beat2g1.dynamics.physical_series`
with the default :class:`~beat2g1.dynamics.DynamicsConfig`), the clips and frames, and the worst clips.  Run it on
datasets built from the same corpus by two versions of the retargeter to see what a version changed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from beat2g1.dataset import open_dataset
from beat2g1.dynamics import DynamicsConfig, physical_series
from beat2g1.motion import RobotMotion
from beat2g1.robot import load_g1
from benchmark.scoring.metric_set import _over_limit, _zmp_outside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", nargs="+", type=Path)
    parser.add_argument("--split", default="val")
    args = parser.parse_args()
    robot, config = load_g1(), DynamicsConfig()
    for folder in args.datasets:
        shares: dict[str, list[tuple[str, int, int]]] = {"ZMP out": [], "Over limit": []}
        for clip in open_dataset(folder).split(args.split):
            series = physical_series(RobotMotion.from_qpos(clip.qpos, clip.fps), config, robot)
            for name, flag in (("ZMP out", _zmp_outside), ("Over limit", _over_limit)):
                flagged, defined = flag(series)
                shares[name].append((clip.clip_id, int(np.count_nonzero(flagged & defined)),
                                     int(np.count_nonzero(defined))))
        print(f"\n{folder} ({args.split}: {len(shares['ZMP out'])} clips, "
              f"{sum(n for _, _, n in shares['ZMP out'])} frames)")
        for name, rows in shares.items():
            total = sum(n for _, _, n in rows)
            worst = sorted(rows, key=lambda r: -r[1] / max(r[2], 1))[:3]
            print(f"  {name:10s} {sum(k for _, k, _ in rows) / max(total, 1):.3f}   worst clips: "
                  + ", ".join(f"{c} {k / max(n, 1):.2f}" for c, k, n in worst))


if __name__ == "__main__":
    main()
