"""Batched SMPL-X joint FK throughput vs naive Python references, one core.

Usage: python perf/smplx_fk.py [--frames 65536] [--repeats 5] [--loop-frames 400]

Prints frames/s (all 55 joints: world position + rotation, Z-up) for
  * beat2g1 ``joint_fk`` with freshly allocated output, with ``out=`` reusing the previous result, and in the
    native Y-up frame;
  * scipy, vectorised over frames but joint by joint (``Rotation.from_rotvec`` on all frames of a joint, then
    batched ``np.matmul``) -- a straightforward numpy implementation;
  * the naive reference: per frame, per joint, ``Rotation.from_rotvec`` and 3x3 products in Python (timed on
    ``--loop-frames`` frames and scaled);
and the ratios against the naive loop measured in the same run, plus the largest difference from it.  The rest
joints (``rest_joints``, once per take) are computed outside the timed loop; their cost is printed too.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: small matmuls must not fan out to BLAS threads

import argparse  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from beat2g1.smplx import (  # noqa: E402
    CHUNK_FRAMES,
    PARENTS,
    Y_UP_TO_Z_UP,
    joint_fk,
    load_body_model,
    rest_joints,
    standing_trans,
    write_standin_body_model,
)
from beat2g1.timing import best_of, pin_to_one_core  # noqa: E402


def random_motion(frames: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    poses = rng.normal(0.0, 0.5, (frames, 165))
    trans = standing_trans() + np.cumsum(rng.normal(0.0, 0.005, (frames, 3)), axis=0)
    return poses, trans


def naive_loop(rest, poses, trans):
    frames = poses.shape[0]
    positions, rotations = np.empty((frames, 55, 3)), np.empty((frames, 55, 3, 3))
    for t in range(frames):
        for i in range(55):
            local = Rotation.from_rotvec(poses[t, 3 * i:3 * i + 3]).as_matrix()
            if i == 0:
                rotations[t, 0], positions[t, 0] = Y_UP_TO_Z_UP @ local, Y_UP_TO_Z_UP @ (rest[0] + trans[t])
            else:
                p = PARENTS[i]
                rotations[t, i] = rotations[t, p] @ local
                positions[t, i] = positions[t, p] + rotations[t, p] @ (rest[i] - rest[p])
    return positions, rotations


def scipy_per_joint(rest, poses, trans):
    frames = poses.shape[0]
    positions, rotations = np.empty((frames, 55, 3)), np.empty((frames, 55, 3, 3))
    for i in range(55):
        local = Rotation.from_rotvec(poses[:, 3 * i:3 * i + 3]).as_matrix()
        if i == 0:
            rotations[:, 0] = Y_UP_TO_Z_UP @ local
            positions[:, 0] = (rest[0] + trans) @ Y_UP_TO_Z_UP.T
        else:
            p = PARENTS[i]
            np.matmul(rotations[:, p], local, out=rotations[:, i])
            positions[:, i] = positions[:, p] + rotations[:, p] @ (rest[i] - rest[p])
    return positions, rotations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=65536)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--loop-frames", type=int, default=400)
    args = parser.parse_args()
    pin_to_one_core()
    with tempfile.TemporaryDirectory() as folder:
        model = load_body_model(write_standin_body_model(Path(folder) / "standin.npz"))
    betas = np.random.default_rng(1).normal(size=300)
    rest_joints(model, betas)  # warm the cached regressed directions (once per model)
    rest_seconds = best_of(50, lambda: rest_joints(model, betas))
    rest = rest_joints(model, betas)
    poses, trans = random_motion(args.frames)
    previous = joint_fk(rest, poses, trans)  # warm-up

    rows = [
        ("beat2g1 joint_fk, new output", best_of(args.repeats, lambda: joint_fk(rest, poses, trans))),
        ("beat2g1 joint_fk, out= reused", best_of(args.repeats, lambda: joint_fk(rest, poses, trans, out=previous))),
        ("beat2g1 joint_fk, Y-up (z_up=False), new output",
         best_of(args.repeats, lambda: joint_fk(rest, poses, trans, z_up=False))),
        ("scipy from_rotvec per joint, vectorised frames",
         best_of(max(1, args.repeats // 2), lambda: scipy_per_joint(rest, poses, trans))),
    ]
    n = min(args.frames, args.loop_frames)
    loop = best_of(1, lambda: naive_loop(rest, poses[:n], trans[:n])) * args.frames / n
    rows.append(("naive per-frame per-joint loop (scipy)", loop))
    fast, reference = joint_fk(rest, poses[:n], trans[:n]), naive_loop(rest, poses[:n], trans[:n])
    error = max(np.abs(fast.positions - reference[0]).max(), np.abs(fast.rotations - reference[1]).max())

    print(f"SMPL-X joint FK, {args.frames} frames, 55 joints (positions + rotations), 1 core, best of "
          f"{args.repeats}; chunk {CHUNK_FRAMES} frames; stand-in model {model.sha256[:12]}")
    print(f"{'method':52s} {'frames/s':>12s} {'us/frame':>9s} {'vs naive':>9s}")
    for name, seconds in rows:
        print(f"{name:52s} {args.frames / seconds:12,.0f} {seconds / args.frames * 1e6:9.3f} {loop / seconds:8.0f}x")
    print(f"max |joint_fk - naive| over {n} frames: {error:.2e} (m and rotation-matrix entries)")
    print(f"rest_joints (once per take, 300 betas): {rest_seconds * 1e6:.1f} us")


if __name__ == "__main__":
    main()
