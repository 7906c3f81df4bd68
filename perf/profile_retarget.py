"""Where the default preset's time goes: cProfile of retargeting the real BEAT2 take's clips, one core.

Usage: python perf/profile_retarget.py [--input real|kick|clean] [--top N] [--sort cumulative|tottime]

Inputs are prepared as in ``perf/retarget.py`` (not profiled).  The clips are retargeted once to warm up, then
once timed (µs/frame per phase, :attr:`RetargetResult.seconds`) and once under cProfile; it prints the phases and
the top ``N`` functions by cumulative and by self time.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from beat2g1.clip_files import list_clips, read_clip  # noqa: E402
from beat2g1.pipeline.presets import PHASES  # noqa: E402
from beat2g1.retarget import Retargeter, preset  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, MOTION_DEFECTS, write_sample_corpus  # noqa: E402
from beat2g1.segment import segment_corpus  # noqa: E402
from beat2g1.smplx import load_body_model, load_params  # noqa: E402
from beat2g1.timing import pin_to_one_core  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "real"


def inputs(which: str, clips: int) -> tuple[object, list]:
    """The body model and the motions of input ``which`` (as perf/retarget.py prepares them)."""
    with tempfile.TemporaryDirectory() as tmp:
        root = write_sample_corpus(Path(tmp) / "sample")
        body = load_body_model(Path(tmp) / "sample" / BODY_MODEL_FILE)
        if which == "kick":
            return body, [load_params(DATA / "phuma_kick.npy", body_model=body)[0]]
        if which == "clean":
            segment_corpus(root, Path(tmp) / "seg", progress=False)
            paths = [p for p in list_clips(Path(tmp) / "seg" / "clips") if p.stem.split("-")[0] not in MOTION_DEFECTS]
            return body, [read_clip(p)[1] for p in paths[:clips]]
        segment_corpus(DATA / "beat2", Path(tmp) / "real", progress=False)
        return body, [read_clip(p)[1] for p in list_clips(Path(tmp) / "real" / "clips")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", choices=("real", "kick", "clean"), default="real")
    parser.add_argument("--clips", type=int, default=10, help="clean sample clips (default 10)")
    parser.add_argument("--top", type=int, default=30)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--callees", nargs="*", default=[], help="functions (regex) whose callees to print, "
                        "e.g. _exact segment_targets build_report")
    args = parser.parse_args()
    pin_to_one_core()
    body, motions = inputs(args.input, args.clips)
    retargeter = Retargeter(body, preset(args.preset))
    for motion in motions:
        retargeter(motion)   # warm-up
    frames = sum(m.num_frames for m in motions)
    phases = dict.fromkeys(PHASES, 0.0)
    start = time.perf_counter()
    for motion in motions:
        for phase, seconds in retargeter(motion).seconds.items():
            phases[phase] += seconds
    total = time.perf_counter() - start
    print(f"{args.input}: {len(motions)} clips, {frames} frames, {frames / total:,.0f} frames/s; load "
          f"{open('/proc/loadavg').read().split()[0]}")
    print("  µs/frame: " + ", ".join(f"{k} {1e6 * v / frames:.0f}" for k, v in phases.items())
          + f", total {1e6 * total / frames:.0f}")
    profile = cProfile.Profile()
    profile.enable()
    for motion in motions:
        retargeter(motion)
    profile.disable()
    for key in ("cumulative", "tottime"):
        print(f"\n--- top {args.top} by {key} ---")
        pstats.Stats(profile).strip_dirs().sort_stats(key).print_stats(args.top)
    for phase in args.callees:
        print(f"\n--- what {phase} calls ---")
        pstats.Stats(profile).strip_dirs().sort_stats("cumulative").print_callees(phase)


if __name__ == "__main__":
    main()
