"""Throughput of the filter statistics (frames/s, one core), self-collision agreement, ablation time.

Usage: python perf/quality_filters.py [--clips 20] [--frames 300] [--repeats 3] [--ablation-clips 20000] [--json OUT]

Input motion (``filters.synthetic``): ``--clips`` gesture-like clips of ``--frames`` frames (standing
pose plus smooth random arm/waist motion, feet planted), ``--clips // 4`` clips with the arms kept
close to the body (many near-contacts: where hulls and meshes differ), and ``--clips // 4`` clips
that blend in and out of a hand-through-torso pose (constructed self-collisions).  Prints:

  * frames/s per filter statistic, of forward kinematics (shared, computed once per clip), and of all
    filters other than self-collision together, on one pinned core;
  * self-collision: the accelerated check vs the brute-force all-pairs check (fcl on all 544 mesh
    pairs of every frame): frames compared, verdict mismatches, max depth difference, worst-pair
    mismatches; the culling funnel; how the convex hulls differ from the triangle meshes (fcl BVH)
    on the same frames; fcl's own EPA depth vs the MuJoCo depth used; and the MuJoCo depth vs an
    independent direction search (min over 20,000 directions of the hulls' overlap);
  * the time to apply ``filters/example_grid.toml`` to ``--ablation-clips`` synthetic statistics rows
    (evaluation and per-setting report rows; writing CSV/Markdown/PNG separately).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: small matmuls must not fan out to BLAS threads

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from beat2g1.motion import RobotMotion  # noqa: E402
from beat2g1.robot import fk, load_g1  # noqa: E402
from beat2g1.timing import best_of, pin_to_one_core  # noqa: E402
from filters import ClipKinematics, SelfCollisionChecker, load_config, load_grid  # noqa: E402
from filters.ablate import apply_grid, write_reports  # noqa: E402
from filters.registry import get, registered  # noqa: E402
from filters.synthetic import HAND_IN_TORSO, gesture_motion, synthetic_statistics_table  # noqa: E402

CLOSE_ARMS = {"shoulder_roll": (0.12, 0.0), "shoulder_pitch": (0.4, -0.2)}


def hand_in_torso(robot, frames: int, seed: int) -> RobotMotion:
    """Gesture motion blended in and out of the hand-through-torso pose (triangular weight, middle half)."""
    motion = gesture_motion(frames, seed, robot)
    weight = np.clip(1.5 - np.abs(np.arange(frames) - frames / 2) / (frames / 4), 0.0, 1.0)
    q = motion.q.copy()
    for name, value in HAND_IN_TORSO.items():
        j = robot.joint_index(name)
        q[:, j] = (1 - weight) * q[:, j] + weight * value
    return RobotMotion(motion.root_pos, motion.root_quat_wxyz, q, motion.fps)


def motions(robot, clips: int, frames: int) -> dict[str, list[RobotMotion]]:
    return {
        "gesture": [gesture_motion(frames, seed, robot) for seed in range(clips)],
        "close arms": [gesture_motion(frames, 1000 + seed, robot, style=CLOSE_ARMS) for seed in range(clips // 4)],
        "hand in torso": [hand_in_torso(robot, frames, 2000 + seed) for seed in range(clips // 4)],
    }


def throughput(robot, config, groups, repeats: int) -> dict[str, float]:
    everything = [m for group in groups.values() for m in group]
    frames = sum(m.num_frames for m in everything)
    clips = [ClipKinematics.from_motion(m, m.duration, robot) for m in everything]
    SelfCollisionChecker.for_robot(robot)  # build (load meshes) outside the timing
    out = {"frames": frames}
    out["forward kinematics (shared)"] = frames / best_of(repeats, lambda: [
        ClipKinematics.from_motion(m, m.duration, robot) for m in everything])
    others = 0.0
    for declared in registered():
        section = config.section(declared.name)
        seconds = best_of(repeats, lambda f=declared, section=section: [f.statistics(clip, section) for clip in clips])
        out[declared.name] = frames / seconds
        if declared.name != "self_collision":
            others += seconds
    out["all filters except self_collision"] = frames / others
    collision, section = get("self_collision").statistics, config.self_collision
    for group, members in groups.items():
        sub = [ClipKinematics.from_motion(m, m.duration, robot) for m in members]
        n = sum(c.num_frames for c in sub)
        out[f"self_collision on '{group}' clips"] = n / best_of(repeats, lambda sub=sub: [
            collision(c, section) for c in sub])
    return out


def sample_motions() -> dict[str, list[RobotMotion]]:
    """Every clip of the sample corpus, segmented and retargeted with the default preset (not timed)."""
    from beat2g1.retarget import default_config
    from beat2g1.retarget.run import SegmentedClips, retarget_clips
    from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus
    from beat2g1.segment import segment_corpus

    with tempfile.TemporaryDirectory() as tmp:
        root = write_sample_corpus(Path(tmp) / "sample")
        segment_corpus(root, Path(tmp) / "seg", progress=False)
        retarget_clips(SegmentedClips(Path(tmp) / "seg" / "clips"), Path(tmp) / "g1",
                       Path(tmp) / "sample" / BODY_MODEL_FILE, default_config(), progress=False)
        clips = []
        for path in sorted((Path(tmp) / "g1" / "clips").glob("*.npz")):
            with np.load(path) as data:
                clips.append(RobotMotion.from_qpos(data["qpos"], float(data["fps"])))
    return {"sample corpus": clips}


def agreement(robot, groups) -> dict[str, object]:
    hull, mesh = SelfCollisionChecker.for_robot(robot), SelfCollisionChecker(robot, "mesh")
    out: dict[str, object] = {}
    totals = {"frames": 0, "verdict mismatches": 0, "worst pair mismatches": 0, "max depth difference m": 0.0,
              "brute-force seconds": 0.0, "accelerated seconds": 0.0}
    funnel = {"pairs": 0, "sphere": 0, "box": 0, "narrow": 0}
    compare = {"frames": 0, "hull collides": 0, "mesh collides": 0, "mesh only": 0, "hull only": 0}
    hull_only_depth, both_depth, epa_error = [], [], []
    directions = sphere_directions()
    searched: list[tuple[float, float]] = []
    for group, members in groups.items():
        for motion in members:
            poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot, sole_points=False)
            start = time.perf_counter()
            fast = hull.check(poses)
            totals["accelerated seconds"] += time.perf_counter() - start
            start = time.perf_counter()
            slow = hull.check_brute_force(poses)
            totals["brute-force seconds"] += time.perf_counter() - start
            totals["frames"] += motion.num_frames
            totals["verdict mismatches"] += int((fast.colliding != slow.colliding).sum())
            both = fast.colliding & slow.colliding
            totals["worst pair mismatches"] += int((fast.worst_pair[both] != slow.worst_pair[both]).sum())
            totals["max depth difference m"] = max(totals["max depth difference m"],
                                                   float(np.abs(fast.depth_m - slow.depth_m).max()))
            for key in funnel:
                funnel[key] += fast.counts[key]
            pairs = hull.mesh_pairs[fast.hit_mesh_pairs]
            epa = hull.fcl_epa_depths(poses, fast.hit_frames, pairs)
            epa_error.append(epa[epa >= 0] - fast.hit_depth_m[epa >= 0])
            if fast.hit_depth_m.size:  # independent check of the deepest pair of the clip
                k = int(np.argmax(fast.hit_depth_m))
                a, b = (hull.meshes[i] for i in pairs[k])
                t = fast.hit_frames[k]
                world = [poses.positions[t, m.body] + m.hull_vertices @ poses.rotations[t, m.body].T for m in (a, b)]
                overlap = (world[0] @ directions.T).max(axis=0) - (world[1] @ directions.T).min(axis=0)
                searched.append((float(fast.hit_depth_m[k]), float(overlap.min())))
            meshes = mesh.check(poses)
            compare["frames"] += motion.num_frames
            compare["hull collides"] += int(fast.colliding.sum())
            compare["mesh collides"] += int(meshes.colliding.sum())
            compare["mesh only"] += int((meshes.colliding & ~fast.colliding).sum())
            hull_only = fast.colliding & ~meshes.colliding
            compare["hull only"] += int(hull_only.sum())
            hull_only_depth.append(fast.depth_m[hull_only])
            both_depth.append(fast.depth_m[fast.colliding & meshes.colliding])
        out[group] = {"frames": sum(m.num_frames for m in members)}
    hull_only_depth, both_depth = np.concatenate(hull_only_depth), np.concatenate(both_depth)
    for label, depth in (("hull-only frames: hull depth m", hull_only_depth),
                         ("frames where both collide: hull depth m", both_depth)):
        compare[label] = ({q: float(np.percentile(depth, q)) for q in (50, 90, 99, 100)} if depth.size else {})
    epa_error = np.abs(np.concatenate(epa_error))
    out["depth: fcl EPA vs MuJoCo, colliding mesh pairs"] = {
        "pairs": int(epa_error.size), "max abs error m": float(epa_error.max(initial=0.0)),
        "p99 abs error m": float(np.percentile(epa_error, 99)) if epa_error.size else 0.0,
        "median abs error m": float(np.median(epa_error)) if epa_error.size else 0.0}
    gaps = np.array([s - d for d, s in searched])
    out["depth: MuJoCo vs direction search (deepest pair of each clip)"] = {
        "clips": len(searched), "max (search - depth) m": float(gaps.max(initial=0.0)),
        "min (search - depth) m": float(gaps.min(initial=0.0))}
    out["agreement"] = totals
    out["culling funnel (frame x mesh-pair tests)"] = funnel
    out["hull vs mesh"] = compare
    return out


def sphere_directions(n: int = 20000) -> np.ndarray:
    """``n`` unit vectors on a Fibonacci sphere (spacing ~1.6 degrees for 20,000)."""
    k = np.arange(n) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / n), np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])


def ablation(clips: int, repeats: int) -> dict[str, float]:
    table = synthetic_statistics_table(clips, seed=0)
    grid = load_grid(Path(__file__).resolve().parents[1] / "filters" / "example_grid.toml", table.config)
    apply_grid(table, grid)  # warm-up
    evaluate = best_of(repeats, lambda: apply_grid(table, grid))
    with_rows = best_of(repeats, lambda: apply_grid(table, grid).rows())
    result = apply_grid(table, grid)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        write_reports(result, folder, table, grid, "synthetic")
        written = time.perf_counter() - start
    return {"clips": clips, "settings": len(grid.settings), "evaluate s": evaluate,
            "evaluate + report rows s": with_rows, "write csv+md+png s": written}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=20)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ablation-clips", type=int, default=20000)
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    parser.add_argument("--sample", action="store_true",
                        help="use every retargeted clip of the sample corpus instead of synthetic motion")
    args = parser.parse_args()
    pin_to_one_core()
    robot, config = load_g1(), load_config()
    groups = sample_motions() if args.sample else motions(robot, args.clips, args.frames)
    speed = throughput(robot, config, groups, args.repeats)
    checks = agreement(robot, groups)
    abl = ablation(args.ablation_clips, args.repeats)

    print(f"Filter statistics, 1 core, best of {args.repeats}; robot {robot.asset.sha256[:12]}; "
          f"{speed['frames']} frames in {sum(len(g) for g in groups.values())} clips "
          f"({', '.join(f'{len(g)} {k}' for k, g in groups.items())}) of {args.frames} frames")
    print(f"{'statistic':44s} {'frames/s':>12s} {'us/frame':>9s}")
    for name, fps in speed.items():
        if name != "frames":
            print(f"{name:44s} {fps:12,.0f} {1e6 / fps:9.2f}")
    agree = checks["agreement"]
    pairs = len(SelfCollisionChecker.for_robot(robot).mesh_pairs)
    brute, fast = agree["frames"] / agree["brute-force seconds"], agree["frames"] / agree["accelerated seconds"]
    print(f"\nSelf-collision, accelerated vs brute force (fcl on all {pairs} mesh pairs, every frame): "
          f"{agree['frames']} frames compared, {agree['verdict mismatches']} verdict mismatches, "
          f"{agree['worst pair mismatches']} worst-pair mismatches, max depth difference "
          f"{agree['max depth difference m'] * 1e3:.4f} mm; brute force {brute:,.0f} frames/s, accelerated {fast:,.0f}")
    funnel = checks["culling funnel (frame x mesh-pair tests)"]
    print("Culling funnel per frame: " + ", ".join(f"{k} {v / agree['frames']:.2f}" for k, v in funnel.items()))
    print("Hull vs mesh on the same frames: " + json.dumps(checks["hull vs mesh"]))
    for key in ("depth: fcl EPA vs MuJoCo, colliding mesh pairs",
                "depth: MuJoCo vs direction search (deepest pair of each clip)"):
        print(f"{key}: " + json.dumps(checks[key]))
    print(f"\nAblation: {abl['settings']} settings x {abl['clips']} clips: evaluate {abl['evaluate s'] * 1e3:.1f} ms, "
          f"with per-setting report rows {abl['evaluate + report rows s'] * 1e3:.1f} ms; writing CSV + Markdown + PNG "
          f"{abl['write csv+md+png s']:.2f} s")
    if args.json:
        Path(args.json).write_text(json.dumps({"throughput frames/s": speed, **checks, "ablation": abl}, indent=2))


if __name__ == "__main__":
    main()
