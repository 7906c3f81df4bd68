"""The subject's own CoM and ZMP against its own feet: de Leva's points between joints (old) and the mesh's (new).

Usage: python perf/subject_balance.py [--near-floor-m 0.03]

Inputs (as in ``perf/retarget.py``): the real BEAT2 take (``tests/data/real/beat2``) cut into its 6 utterance
clips, and the real PHUMA kick (``tests/data/real/phuma_kick.npy``), with the sample corpus's stand-in body model;
contacts by the default :class:`beat2g1.retarget.config.ContactSpec`.  Per clip and model it prints:

* ``com out`` / ``zmp out``: the share of frames with the CoM's floor projection / the ZMP outside the support
  polygon of the planted soles (``SubjectBalance.*_outside_share``: frames with no foot planted count outside);
* ``worst``: how far outside (m) the farthest such frame is, over the frames with a foot planted;
* ``zmp out 2 / 1``: the ZMP's outside share on the double- and on the single-support frames;
* ``fwd p10/50/90``: the CoM's horizontal offset (m) in front of the mid-ankle point, along the pelvis heading
  (the pelvis joint's forward axis, SMPL-X's canonical +z, projected on the floor);
* ``near``: the new model again with every foot whose heel or toe is within ``--near-floor-m`` of its planted
  height counted as support, whatever the contact labels say (how much of what is left is the labels').

"old" is the same code on the same body model with its faces and skinning weights removed: de Leva's CoM
positions along the segments between SMPL-X joints (the model before the mesh centroids).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from beat2g1.clip_files import list_clips, read_clip  # noqa: E402
from beat2g1.retarget.clip import subject_floor  # noqa: E402
from beat2g1.retarget.config import ContactSpec  # noqa: E402
from beat2g1.retarget.contacts import POINT_JOINTS, detect_contacts  # noqa: E402
from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus  # noqa: E402
from beat2g1.segment import segment_corpus  # noqa: E402
from beat2g1.smplx import (  # noqa: E402
    JOINT_NAMES,
    LEFT_ANKLE,
    PELVIS,
    RIGHT_ANKLE,
    Y_UP_TO_Z_UP,
    BodyModel,
    joint_fk,
    load_body_model,
    load_params,
    rest_joints,
)
from beat2g1.smplx.balance import SubjectBalance, _soles, mass_parts, subject_balance  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "real"


def _worst(margin: np.ndarray, planted: np.ndarray) -> float:
    """How far outside (m, >= 0) the farthest frame with a foot planted is."""
    finite = margin[planted.any(axis=1) & np.isfinite(margin)]
    return float(max(0.0, -finite.min())) if finite.size else float("nan")


def _row(label: str, balance: SubjectBalance, planted: np.ndarray, forward: np.ndarray) -> str:
    both, single = planted.all(axis=1), planted.any(axis=1) & ~planted.all(axis=1)
    zmp_out = ~(balance.zmp_margin_m >= 0.0)
    split = [f"{zmp_out[m].mean():.2f}" if m.any() else "  - " for m in (both, single)]
    p10, p50, p90 = np.percentile(forward, [10, 50, 90])
    return (f"  {label:4s} com out {balance.com_outside_share:5.1%} worst {_worst(balance.com_margin_m, planted):.3f}"
            f" | zmp out {balance.zmp_outside_share:5.1%} worst {_worst(balance.zmp_margin_m, planted):.3f}"
            f" (2 / 1: {split[0]} / {split[1]}) | fwd p10/50/90 {p10:+.3f} {p50:+.3f} {p90:+.3f}")


def report(name: str, motion, body: BodyModel, old: BodyModel, near_floor_m: float) -> None:
    fps = float(motion.mocap_frame_rate)
    rest = rest_joints(body, motion.betas)
    human = joint_fk(rest, motion.poses, motion.trans, z_up=True)
    floor = subject_floor(body, motion.betas)
    contacts = detect_contacts(human, (rest @ Y_UP_TO_Z_UP.T)[POINT_JOINTS, 2] - floor, fps, ContactSpec())
    planted = contacts.planted
    near = planted | (contacts.clearance.reshape(-1, 2, 2).min(axis=2) < near_floor_m)
    P = human.positions
    heading = human.rotations[:, PELVIS] @ np.array([0.0, 0.0, 1.0])
    heading = heading[:, :2] / np.linalg.norm(heading[:, :2], axis=1, keepdims=True)
    middle = 0.5 * (P[:, LEFT_ANKLE, :2] + P[:, RIGHT_ANKLE, :2])
    print(f"{name}: {len(P)} frames, a foot planted on {planted.any(axis=1).mean():.0%}, both on "
          f"{planted.all(axis=1).mean():.0%}; near the floor ({near_floor_m * 100:.0f} cm): a foot on "
          f"{near.any(axis=1).mean():.0%}, both on {near.all(axis=1).mean():.0%}")
    for label, model, feet in (("old", old, planted), ("new", body, planted), ("near", body, near)):
        balance = subject_balance(model, motion.betas, human, feet, floor, fps)
        forward = np.einsum("ti,ti->t", balance.com_m[:, :2] - middle, heading)
        print(_row(label, balance, feet, forward))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--near-floor-m", type=float, default=0.03,
                        help="the 'near' rows' support: feet within this of their planted height (default 0.03)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        write_sample_corpus(Path(tmp) / "sample")
        segment_corpus(DATA / "beat2", Path(tmp) / "real", progress=False)
        body = load_body_model(Path(tmp) / "sample" / BODY_MODEL_FILE)
        clips = [(path.stem, read_clip(path)[1]) for path in list_clips(Path(tmp) / "real" / "clips")]
    kick, _ = load_params(DATA / "phuma_kick.npy", body_model=body)
    clips.append(("phuma_kick", kick))
    old = dataclasses.replace(body, faces=None, weights=None)
    betas = tuple(np.asarray(clips[0][1].betas, dtype=np.float64).tolist())
    parts = mass_parts(body, betas)
    sole = _soles(body, betas)[0]
    print(f"body model: {body.description[:40]}...; new: {parts.method}, {len(parts.joints)} parts; old: "
          f"{mass_parts(old, betas).method}")
    print(f"left sole (ankle frame, m): heel {sole[:, 2].min():+.3f} toe {sole[:, 2].max():+.3f} across "
          f"{sole[:, 0].min():+.3f}..{sole[:, 0].max():+.3f}\n")
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    assert index["pelvis"] == PELVIS
    for name, motion in clips:
        report(name, motion, body, old, args.near_floor_m)


if __name__ == "__main__":
    main()
