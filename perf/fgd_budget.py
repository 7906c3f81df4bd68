"""The FGD encoder's window bound: its time, memory and what it changes in the scores.

Usage: python perf/fgd_budget.py --dataset DIR --submissions DIR [--out DIR]

``DIR`` is a built dataset and ``--submissions`` the reference rows' folders (``beat2g1 baselines --out``), e.g. a
1-hour rehearsal's ``dataset`` and ``submissions``.  Trains, on the train split, in this process (2 torch threads):

* ``all``: every window (``max_windows=None``, the recipe before the bound), and ``bounded``: the default recipe
  (``TrainingRecipe.max_windows``), each with its seconds, optimizer steps and the growth of this process's peak
  RSS during it (``ru_maxrss``; ``all`` runs second so its larger arrays do not hide the bounded run's);
* ``half A`` / ``half B``: the default recipe on two disjoint halves of the train split's clips (alternate clips
  in clip-id order, so both halves hold every speaker);

then the FGD of every submission's sample 0 against the val split with each encoder (all windows of all clips,
as ``beat2g1 score`` pools them) and the rows' order under each.  The bound keeps the scores when the bounded
encoder orders the rows as the all-windows one does; the feature space is stable when the two halves (no clip in
common) order them alike with close values.  Exit 1 when an order differs.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

from beat2g1.dataset import open_dataset
from beat2g1.motion import RobotMotion
from beat2g1.robot import load_g1
from benchmark.fgd import TrainingRecipe, train_encoder
from benchmark.metrics.frechet import frechet_distance, gaussian
from benchmark.submission import open_submission

EPSILON = 1e-6


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True, type=Path)
    parser.add_argument("--submissions", required=True, type=Path)
    parser.add_argument("--out", type=Path, default=None, help="keep the encoder files here")
    args = parser.parse_args()
    torch.set_num_threads(2)
    robot = load_g1()
    train = open_dataset(args.dataset).split("train").clip_ids
    halves = {"half A": train[0::2], "half B": train[1::2]}
    runs = [("bounded", TrainingRecipe(), None), *((name, TrainingRecipe(), ids) for name, ids in halves.items()),
            ("all", replace(TrainingRecipe(), max_windows=None), None)]
    encoders = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, recipe, ids in runs:
            before, started = _peak_rss_mb(), time.perf_counter()
            encoder = train_encoder(args.dataset, folder / f"{name.replace(' ', '_')}.safetensors", recipe=recipe,
                                    progress=False, clip_ids=ids)
            seconds = time.perf_counter() - started
            losses = encoder.losses
            steps = len(losses["epochs"]) * -(-losses["windows"] // recipe.batch_size)
            print(f"{name:8s} {seconds:7.1f} s  {steps:5d} steps  {losses['windows']:6d} of "
                  f"{losses['windows_available']:6d} windows  loss {losses['final']['loss']:.4f}  peak RSS "
                  f"{_peak_rss_mb():6.0f} MB (+{_peak_rss_mb() - before:.0f})", flush=True)
            encoders[name] = encoder

    val = list(open_dataset(args.dataset).split("val"))
    references = [RobotMotion.from_qpos(clip.qpos, clip.fps) for clip in val]
    rows = sorted(p for p in args.submissions.iterdir() if (p / "submission.json").is_file())
    predictions = {}
    for row in rows:
        submission = open_submission(row)
        predictions[row.name] = [submission.load_sample(clip.clip_id, 0, reference=clip) for clip in val]
    print(f"\nFGD of sample 0 against the val split ({len(val)} clips), per encoder:")
    print(f"{'row':22s}" + "".join(f"{name:>10s}" for name in encoders))
    table = {}
    for name, encoder in encoders.items():
        reference = gaussian(encoder.features(references, robot))
        table[name] = {row: frechet_distance(*reference, *gaussian(encoder.features(motions, robot)), epsilon=EPSILON)
                       for row, motions in predictions.items()}
    for row in predictions:
        print(f"{row:22s}" + "".join(f"{table[name][row]:10.3f}" for name in encoders))
    orders = {name: tuple(sorted(values, key=values.get)) for name, values in table.items()}
    for name, order in orders.items():
        same = "same order as all" if order == orders["all"] else "ORDER DIFFERS from all"
        print(f"  order under {name:8s}: {' < '.join(order)}  ({same})")
    spread = [abs(table["half A"][row] - table["half B"][row]) / max(table["all"][row], 1e-9) for row in predictions]
    print(f"  halves A vs B: largest difference {max(spread):.1%} of the all-windows FGD")
    return 0 if all(order == orders["all"] for order in orders.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
