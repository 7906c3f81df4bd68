"""FGD encoder: training time on a dataset, and feature-extraction throughput, 2 torch threads.

Usage: python perf/fgd.py --dataset DIR [--epochs N] [--frames 108000] [--out PATH] [--cpu-capabilities LIST]

Prints
  * the seconds ``train_encoder`` takes on DIR's train split with the default recipe (or ``--epochs``), with its
    initial and final loss and the file's sha256;
  * feature-extraction frames/s of the trained encoder (model in eval) on ``--frames`` frames of random in-limit
    motion (clips of 600 frames): node features (fixed-base FK, velocities) and the encoder, separately and in all;
  * with ``--cpu-capabilities default,avx2`` (values of ``ATEN_CPU_CAPABILITY``), the sha256 of the same training
    run in a fresh process under each setting, and whether it is the file above: a stand-in for two different
    CPUs (the kernels torch dispatches to, and so the order of their sums, change with the setting).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from beat2g1.motion import RobotMotion
from beat2g1.robot import load_g1
from benchmark.fgd import ENCODER_FILE, TrainingRecipe, node_features, train_encoder


def random_motions(robot, frames: int, clip_frames: int = 600, seed: int = 0) -> list[RobotMotion]:
    """In-limit joint angles, a random-walk base and random base orientations, cut into clips."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.joint_lower, robot.joint_upper, (frames, robot.joint_lower.size))
    root_pos = robot.standing_root_position + np.cumsum(rng.normal(0.0, 0.01, (frames, 3)), axis=0)
    quat = rng.normal(size=(frames, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return [RobotMotion(root_pos[s:s + clip_frames], quat[s:s + clip_frames], q[s:s + clip_frames])
            for s in range(0, frames, clip_frames)]


_TRAIN_AND_PRINT = """
import sys, tempfile
from dataclasses import replace
from pathlib import Path
from benchmark.fgd import TrainingRecipe, train_encoder
with tempfile.TemporaryDirectory() as tmp:
    recipe = replace(TrainingRecipe(), epochs=int(sys.argv[2]))
    print(train_encoder(sys.argv[1], Path(tmp) / "e.safetensors", recipe=recipe, progress=False).sha256)
"""


def _train_in_subprocess(dataset: str, epochs: int, capability: str) -> tuple[str, float]:
    """(sha256, seconds) of the default-recipe training in a fresh process with ``ATEN_CPU_CAPABILITY``."""
    env = {**os.environ, "ATEN_CPU_CAPABILITY": capability, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _TRAIN_AND_PRINT, dataset, str(epochs)], env=env,
                          capture_output=True, text=True, check=True)
    return done.stdout.split()[-1], time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default=None, metavar="DIR", help="dataset folder to train on")
    parser.add_argument("--epochs", type=int, default=None, help="training epochs (default: the recipe's)")
    parser.add_argument("--frames", type=int, default=108_000, help="frames of motion to extract features from")
    parser.add_argument("--out", default=None, metavar="PATH", help="encoder file (default: a temporary folder)")
    parser.add_argument("--cpu-capabilities", default="", metavar="LIST",
                        help="comma-separated ATEN_CPU_CAPABILITY values to retrain under, in subprocesses")
    args = parser.parse_args()
    if args.dataset is None:
        parser.print_usage()
        print("perf/fgd.py: --dataset DIR is required (e.g. the demo's out/dataset)", file=sys.stderr)
        return 2
    torch.set_num_threads(2)
    recipe = TrainingRecipe() if args.epochs is None else replace(TrainingRecipe(), epochs=args.epochs)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / ENCODER_FILE
        started = time.perf_counter()
        encoder = train_encoder(args.dataset, out, recipe=recipe, progress=False)
        seconds = time.perf_counter() - started
        losses = encoder.losses
        print(f"training: {seconds:.1f} s, {recipe.epochs} epochs on {losses['windows']} windows, loss "
              f"{losses['initial']['loss']:.4f} -> {losses['final']['loss']:.4f}; sha256 {encoder.sha256}")

    for capability in filter(None, args.cpu_capabilities.split(",")):
        sha256, seconds = _train_in_subprocess(args.dataset, recipe.epochs, capability)
        same = "same file" if sha256 == encoder.sha256 else "DIFFERENT file"
        print(f"ATEN_CPU_CAPABILITY={capability}: sha256 {sha256} ({seconds:.1f} s): {same}")

    robot = load_g1()
    motions = random_motions(robot, args.frames)
    encoder.features(motions[:2], robot)  # warm-up
    started = time.perf_counter()
    nodes = [node_features(m, robot) for m in motions]
    nodes_seconds = time.perf_counter() - started
    started = time.perf_counter()
    features = encoder.features_from_nodes(nodes)
    encode_seconds = time.perf_counter() - started
    started = time.perf_counter()
    encoder.features(motions, robot)
    total_seconds = time.perf_counter() - started
    print(f"features: {args.frames} frames -> {features.shape[0]} windows of {encoder.config.window_frames} frames")
    print(f"  node features {args.frames / nodes_seconds:12,.0f} frames/s ({nodes_seconds:.2f} s)")
    print(f"  encoder       {args.frames / encode_seconds:12,.0f} frames/s ({encode_seconds:.2f} s, "
          f"{features.shape[0] / encode_seconds:,.0f} windows/s)")
    print(f"  end to end    {args.frames / total_seconds:12,.0f} frames/s ({total_seconds:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
