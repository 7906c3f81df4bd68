"""Retargeting: the default preset against the GMR preset on the same sample clips, one core.

Usage: python perf/retarget.py [--clips N]

Generates and segments the sample corpus in a temporary folder (not timed), then retargets the clips of
the clean takes with both presets in the same process and prints, per preset: frames/s end to end
(SMPL-X FK + targets + IK + grounding), mean body position error and its 95th percentile over frames
(per body, averaged) against that preset's own targets, limb direction error against the subject
(comparable across presets), mean jerk of the result, solves per frame, and frames with hand-body
penetration; then the same for the deliberately bad takes.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from beat2g1.clip_files import list_clips, read_clip  # noqa: E402
from beat2g1.retarget import Retargeter, preset  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, MOTION_DEFECTS, write_sample_corpus  # noqa: E402
from beat2g1.segment import segment_corpus  # noqa: E402
from beat2g1.smplx import load_body_model  # noqa: E402
from beat2g1.timing import pin_to_one_core  # noqa: E402


def measure(retargeter: Retargeter, motions: list) -> dict:
    start = time.perf_counter()
    reports = [retargeter(m).report for m in motions]
    seconds = time.perf_counter() - start
    frames = sum(r.frames for r in reports)
    errors = np.concatenate([[v[0] for v in r.position_error.values()] for r in reports])
    p95 = np.concatenate([[v[1] for v in r.position_error.values()] for r in reports])  # per clip and body
    return {
        "frames/s": frames / seconds, "mean err (mm)": 1000 * errors.mean(), "p95 err (mm)": 1000 * p95.mean(),
        "limb dir (deg)": np.mean([r.limb_direction_error_deg for r in reports]),
        "jerk (m/s^3)": np.average([r.mean_jerk for r in reports], weights=[r.frames for r in reports]),
        "solves/frame": sum(r.iterations_mean * r.frames for r in reports) / frames,
        "penetration frames": sum(r.hand_penetration_frames for r in reports),
        "unreached frames": sum(r.unreached_frames for r in reports), "frames": frames,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=40, help="clean clips to use (default 40)")
    args = parser.parse_args()
    pin_to_one_core()
    with tempfile.TemporaryDirectory() as tmp:
        root = write_sample_corpus(Path(tmp) / "sample")
        segment_corpus(root, Path(tmp) / "seg", progress=False)
        body = load_body_model(Path(tmp) / "sample" / BODY_MODEL_FILE)
        clips = list_clips(Path(tmp) / "seg" / "clips")
        bad_takes = {take for take in MOTION_DEFECTS}
        clean = [read_clip(p)[1] for p in clips if p.stem.split("-")[0] not in bad_takes][:args.clips]
        bad = [read_clip(p)[1] for p in clips if p.stem.split("-")[0] in bad_takes]
    rows = {}
    for name in ("default", "gmr"):
        retargeter = Retargeter(body, preset(name))
        retargeter(clean[0])  # warm-up
        rows[name] = (measure(retargeter, clean), measure(retargeter, bad))
    keys = list(rows["default"][0])
    for label, index in (("clean takes", 0), ("deliberately bad takes", 1)):
        print(f"\n{label}: {rows['default'][index]['frames']} frames, 1 core")
        print(f"{'preset':10s}" + "".join(f"{k:>19s}" for k in keys[:-1]))
        for name, values in rows.items():
            print(f"{name:10s}" + "".join(f"{values[index][k]:19.3f}" for k in keys[:-1]))
    speed = rows["default"][0]["frames/s"] / rows["gmr"][0]["frames/s"]
    print(f"\ndefault vs gmr on clean takes: {speed:.2f}x frames/s")


if __name__ == "__main__":
    main()
