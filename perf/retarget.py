"""Retargeting: the default preset against the GMR preset on the same clips, one core.

Usage: python perf/retarget.py [--clips N]

Inputs: real recorded motion (``tests/data/real/phuma_kick.npy``, PHUMA, SMPL-X parameters) and the clips of
the sample corpus's clean takes (generated and segmented in a temporary folder, not timed), then the
deliberately bad takes.  Both presets run in the same process; per preset it prints: frames/s end to end
(SMPL-X FK + contacts + targets + IK + grounding + report), mean body position error and its 95th percentile
(per body, averaged) against that preset's own targets, limb direction error against the subject (comparable
across presets), mean body jerk, solves per frame, frames with hand-body penetration; and contact
preservation (the report's ``contacts``, frame-weighted over clips): on the subject's planted frames the
robot's sole height p50/p90 and horizontal sole speed p90, the benchmark's C-Slide, knee-on-stop share,
joint jerk of the robot and of the subject, knee velocity energy share above 6 Hz of the robot and subject.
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
from beat2g1.retarget.report import contact_summary  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, MOTION_DEFECTS, write_sample_corpus  # noqa: E402
from beat2g1.segment import segment_corpus  # noqa: E402
from beat2g1.smplx import load_body_model, load_params  # noqa: E402
from beat2g1.timing import pin_to_one_core  # noqa: E402

REAL_MOTION = Path(__file__).resolve().parents[1] / "tests" / "data" / "real" / "phuma_kick.npy"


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
        "unreached frames": sum(r.unreached_frames for r in reports),
        **contact_summary([r.contacts for r in reports], [r.frames for r in reports]),
        "frames": frames,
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
    real, _ = load_params(REAL_MOTION)
    sets = (("real motion (PHUMA kick)", [real]), ("sample corpus, clean takes", clean),
            ("sample corpus, deliberately bad takes", bad))
    rows = {}
    for name in ("default", "gmr"):
        retargeter = Retargeter(body, preset(name))
        retargeter(clean[0])  # warm-up
        rows[name] = [measure(retargeter, motions) for _, motions in sets]
    keys = list(rows["default"][0])[:-1]
    for index, (label, _) in enumerate(sets):
        print(f"\n{label}: {rows['default'][index]['frames']} frames, 1 core")
        print(f"{'figure':22s}" + "".join(f"{name:>12s}" for name in rows))
        for key in keys:
            print(f"{key:22s}" + "".join(f"{rows[name][index][key]:12.3f}" if rows[name][index][key] is not None
                                         else f"{'-':>12s}" for name in rows))
    for index, (label, _) in enumerate(sets[:2]):
        speed = rows["default"][index]["frames/s"] / rows["gmr"][index]["frames/s"]
        print(f"default vs gmr, {label}: {speed:.2f}x frames/s")


if __name__ == "__main__":
    main()
