"""Retargeting: the default preset against the GMR preset on the same clips, one core, judged by the filters.

Usage: python perf/retarget.py [--clips N] [--rounds R]

Inputs (prepared, not timed): the real BEAT2 take (``tests/data/real/beat2``, cut at its real word alignment, with
the sample's stand-in body model), the real PHUMA kick (``tests/data/real/phuma_kick.npy``), the sample corpus's
clean takes and its deliberately bad takes.  Each clip is retargeted by both presets in turn, ``--rounds`` times;
its time is its fastest round (:func:`beat2g1.pipeline.presets.compare_presets`).  Per input it prints the
clips kept by the default filters and what dropped the rest, frames/s end to end (SMPL-X FK, contacts, targets,
IK, refinement, grounding, checks, report), every figure of :data:`beat2g1.pipeline.presets.FIGURES` beside the
subject's own, the time per phase, and the speed ratio.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from beat2g1.clip_files import list_clips, read_clip  # noqa: E402
from beat2g1.pipeline.presets import compare_presets, format_comparison  # noqa: E402
from beat2g1.retarget import Retargeter, preset  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, MOTION_DEFECTS, write_sample_corpus  # noqa: E402
from beat2g1.segment import segment_corpus  # noqa: E402
from beat2g1.smplx import load_body_model, load_params  # noqa: E402
from beat2g1.timing import pin_to_one_core  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "real"


def _clips(folder: Path) -> list[tuple[str, object, float]]:
    return [(path.stem, clip[1], clip[2].duration) for path in list_clips(folder) for clip in [read_clip(path)]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=40, help="clean sample clips to use (default 40)")
    parser.add_argument("--rounds", type=int, default=2, help="timed rounds per clip and preset (default 2)")
    args = parser.parse_args()
    pin_to_one_core()
    with tempfile.TemporaryDirectory() as tmp:
        root = write_sample_corpus(Path(tmp) / "sample")
        segment_corpus(root, Path(tmp) / "seg", progress=False)
        segment_corpus(DATA / "beat2", Path(tmp) / "real", progress=False)
        body = load_body_model(Path(tmp) / "sample" / BODY_MODEL_FILE)
        sample = _clips(Path(tmp) / "seg" / "clips")
        real_take = _clips(Path(tmp) / "real" / "clips")
    kick, _ = load_params(DATA / "phuma_kick.npy", body_model=body)
    sets = {
        "real BEAT2 take 2_scott_0_1_1 (utterance clips)": real_take,
        "real motion (PHUMA kick)": [("phuma_kick", kick, kick.duration)],
        "sample corpus, clean takes": [c for c in sample if c[0].split("-")[0] not in MOTION_DEFECTS][:args.clips],
        "sample corpus, deliberately bad takes": [c for c in sample if c[0].split("-")[0] in MOTION_DEFECTS],
    }
    retargeters = {name: Retargeter(body, preset(name)) for name in ("default", "gmr")}
    for retargeter in retargeters.values():
        retargeter(real_take[0][1])  # warm-up
    for title, clips in sets.items():
        print("\n" + format_comparison(title, compare_presets(retargeters, clips, rounds=args.rounds)), flush=True)


if __name__ == "__main__":
    main()
