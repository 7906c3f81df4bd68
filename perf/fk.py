"""Batched G1 forward kinematics throughput vs a per-frame MuJoCo ``mj_kinematics`` loop, one core.

Usage: python perf/fk.py [--frames 65536] [--repeats 5]

Prints frames/s (all 30 bodies: world position + rotation) for
  * beat2g1 ``fk`` with freshly allocated output, and with ``out=`` reusing the previous result;
  * the same with the 2 x 14 sole points;
  * MuJoCo: per frame, write qpos, ``mj_kinematics``, copy ``xpos``/``xmat`` of every body out;
and the ratios against the MuJoCo loop measured in the same run.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: small matmuls must not fan out to BLAS threads

import argparse  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from beat2g1.robot import fk, load_g1  # noqa: E402
from beat2g1.timing import best_of, pin_to_one_core  # noqa: E402


def random_motion(robot, frames: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.joint_lower, robot.joint_upper, (frames, robot.joint_lower.size))
    root_pos = np.cumsum(rng.normal(0, 0.01, (frames, 3)), axis=0) + robot.standing_root_position
    quat = rng.normal(size=(frames, 4))
    return root_pos, quat / np.linalg.norm(quat, axis=1, keepdims=True), q


def mujoco_loop(robot, root_pos, root_quat, q):
    model, data = robot.model, mujoco.MjData(robot.model)
    frames = q.shape[0]
    xpos, xmat = np.empty((frames, model.nbody - 1, 3)), np.empty((frames, model.nbody - 1, 9))
    qpos = np.concatenate([root_pos, root_quat, q], axis=1)
    for t in range(frames):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        xpos[t] = data.xpos[1:]
        xmat[t] = data.xmat[1:]
    return xpos, xmat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=65536)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    pin_to_one_core()
    robot = load_g1()
    motion = random_motion(robot, args.frames)
    fk(*motion, robot)  # warm-up

    rows = []
    for soles in (False, True):
        fresh = best_of(args.repeats, lambda soles=soles: fk(*motion, robot, sole_points=soles))
        previous = fk(*motion, robot, sole_points=soles)
        reused = best_of(args.repeats, lambda s=soles, p=previous: fk(*motion, robot, sole_points=s, out=p))
        label = "+ sole points" if soles else "bodies only"
        rows += [(f"beat2g1 fk, new output, {label}", fresh), (f"beat2g1 fk, out= reused, {label}", reused)]
    loop_frames = min(args.frames, 20000)
    sub = tuple(m[:loop_frames] for m in motion)
    loop = best_of(max(1, args.repeats // 2), lambda: mujoco_loop(robot, *sub)) * args.frames / loop_frames
    rows.append(("MuJoCo mj_kinematics per-frame loop", loop))

    print(f"G1 FK, {args.frames} frames, 30 bodies, 1 core, best of {args.repeats}; robot {robot.asset.sha256[:12]}")
    print(f"{'method':48s} {'frames/s':>12s} {'us/frame':>9s} {'vs MuJoCo':>9s}")
    for name, seconds in rows:
        print(f"{name:48s} {args.frames / seconds:12,.0f} {seconds / args.frames * 1e6:9.3f} {loop / seconds:8.1f}x")


if __name__ == "__main__":
    main()
