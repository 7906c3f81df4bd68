"""A stand-in body model in the SMPL-X file format, for offline tests (it is NOT SMPL-X).

The licensed SMPL-X model cannot be shipped (smplx.md §4), so tests and demos use this synthetic file.  It has
the same key names and dtypes as ``SMPLX_NEUTRAL_2020.npz`` for the keys beat2g1 reads -- ``v_template`` (V, 3)
float64, ``shapedirs`` (V, 3, 400) float64, ``J_regressor`` (55, V) float64 dense, ``kintree_table`` (2, 55)
int64 with the root sentinel 4294967295 -- plus ``f`` (F, 3) uint32, ``weights`` (V, 55) float64 and a
``notice`` string (:data:`NOTICE`) that marks it as a stand-in.

Skeleton (config version 1).  All 55 joints of the SMPL-X tree in a T-pose, Y-up, facing +z, subject's left
= +x, built from height ``H`` with the adult segment-length ratios of Drillis & Contini (1966, *Body segment
parameters*, NYU report 1166-03) as drawn by Winter (*Biomechanics and Motor Control of Human Movement*, 4th
ed., 2009, ch. 4 "Anthropometry"); heights above the floor:

==========================  ======================================================================
joint                       placement (fractions of H)
==========================  ======================================================================
hips (1, 2)                 y 0.530 (greater trochanter), x = +-0.050 (hip joint centre, Harrington 2007)
knees (4, 5)                y 0.285
ankles (7, 8)               y 0.039
toe bases (10, 11)          y 0.012, z +0.080 (foot length 0.152: heel z -0.025, toe tip z +0.127)
pelvis (0)                  y 0.560 (0.030 above the hip joints), x = z = 0
spine1/2/3 (3, 6, 9)        evenly spaced between pelvis and neck (1/4, 2/4, 3/4)
neck (12)                   y 0.870 (chin / neck base)
collars (13, 14)            y 0.800, x +-0.040 (medial to the shoulders)
shoulders (16, 17)          y 0.818, x +-0.259/2 (shoulder width 0.259)
elbows, wrists              along +-x: upper arm 0.186, forearm 0.146 (hand 0.108 to the fingertips)
head (15)                   y 0.910; head top 1.000 (a vertex, not a joint)
jaw (22)                    y 0.895, z +0.015
eyes (23, 24)               y 0.936, x +-0.018, z +0.045
fingers (25-54)             index/middle/ring/pinky: knuckle 0.44/0.46/0.44/0.40 hand lengths out
                            from the wrist at z +0.012/+0.004/-0.004/-0.012 H, joints at 0.45 and 0.75 of
                            the knuckle-tip length; thumb from z +0.012 H forward-outward (45 deg)
==========================  ======================================================================

Origin convention like SMPL-X: the model-frame origin is not on the floor.  The template is translated so
that the pelvis is at ``(0, -0.35, 0)`` m; for betas = 0 the floor (the lowest vertex of the soles, 0.039 H
below the ankles) is then at ``y = -(0.560 H + 0.35)`` (-1.33 m for H = 1.75), and the BEAT2-like
``trans = standing_trans(config) = (0, 0.560 H + 0.35, 0)`` puts it on world ``y = 0``.

Mesh.  Each joint is an octahedron of 6 vertices ("bead", radius 1 % of H on the trunk and limbs, 0.6 % on
the toe bases, 0.3-0.4 % on fingers and face) whose mean is exactly the joint; each bone has two more beads at
1/3 and 2/3; extra beads mark the head top, nose, chin, heels, toe tips and fingertips (the soles' lowest
vertices are exactly on the floor, the head top's highest at H).  ``J_regressor`` row j is 1/6 on joint j's
bead, so ``J_regressor @ v_template`` reproduces the joints (to rounding).  ``weights`` put each vertex
fully on its own joint (bone beads on the bone's parent joint).

Shape directions (``shapedirs`` columns; all others are zero; linear, so coefficient 2 doubles the effect):

* beta 0, height: uniform scale about the floor point below the pelvis, +5 % per unit; feet stay on the floor.
* beta 1, shoulder width: shoulder, arm and hand move outwards by 5 % of half the shoulder width per unit
  (0.0113 m at 1.75 m), the collars half as much.
* beta 2, arm length: elbow, wrist and hand scale by 5 % about the shoulder per unit.
* beta 3, leg length: hip-to-ankle 5 % longer per unit, the feet move down with the ankles (0.0245 H per unit,
  so the floor moves too; :func:`standing_trans` is for betas = 0).

Expression directions (columns ``num_betas + i``; small, in metres per unit, head-region vertices only):

* expression 0, jaw drop: jaw bead and chin move down 2 mm (the jaw joint moves 2 mm).
* expression 1, eyes: eye beads move up 1 mm (the eye joints move 1 mm).
* expression 2, lips: the chin moves forward 2 mm (no joint moves).

So expressions move only joints 22-24.  Everything is deterministic (no randomness).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beat2g1.smplx.skeleton import (
    FINGERS,
    HEAD,
    JAW,
    LEFT_ANKLE,
    LEFT_COLLAR,
    LEFT_ELBOW,
    LEFT_EYE,
    LEFT_FOOT,
    LEFT_HIP,
    LEFT_KNEE,
    LEFT_SHOULDER,
    LEFT_WRIST,
    NECK,
    NUM_JOINTS,
    PARENTS,
    PELVIS,
    RIGHT_EYE,
    SPINE1,
    SPINE2,
    SPINE3,
    finger_joints,
)

NOTICE = (
    "beat2g1 stand-in body model -- NOT SMPL-X. Joint layout follows the SMPL-X 55-joint tree; proportions from "
    "published adult body-segment ratios (Winter 2009 / Drillis & Contini). Generated for offline tests; use "
    "your licensed SMPLX_NEUTRAL_2020.npz for real data."
)
#: Model-frame pelvis position (m), like SMPL-X's (the origin is not on the floor).
PELVIS_POSITION = (0.0, -0.35, 0.0)
#: ``kintree_table[0, 0]`` as stored in real SMPL-X files (uint32 -1).
ROOT_SENTINEL = 4294967295

# Fractions of H (see the module docstring table).
_HIP_Y, _KNEE_Y, _ANKLE_Y, _TOE_Y = 0.530, 0.285, 0.039, 0.012
# Hip joint centres sit medial to the trochanters: 0.33 x inter-ASIS width (~0.14 H) + 7 mm from the midline
# (Harrington et al. 2007) ~ 0.05 H, not half the 0.191 H hip breadth.
_HIP_HALF_WIDTH, _SHOULDER_HALF_WIDTH = 0.050, 0.259 / 2
_PELVIS_Y, _NECK_Y, _HEAD_Y, _SHOULDER_Y, _COLLAR_Y, _COLLAR_X = 0.560, 0.870, 0.910, 0.818, 0.800, 0.040
_UPPER_ARM, _FOREARM, _HAND = 0.186, 0.146, 0.108
_FOOT_LENGTH, _HEEL_Z, _TOE_BASE_Z = 0.152, -0.025, 0.080
_JAW, _EYE, _NOSE, _CHIN = (0.0, 0.895, 0.015), (0.018, 0.936, 0.045), (0.0, 0.915, 0.060), (0.0, 0.885, 0.050)
# Fingers (index, middle, pinky, ring; SMPL-X order): knuckle distance from the wrist (hand lengths), knuckle
# z (H), knuckle-to-tip length (hand lengths).
_KNUCKLE = {"index": (0.44, 0.012, 0.53), "middle": (0.46, 0.004, 0.54), "pinky": (0.40, -0.012, 0.45),
            "ring": (0.44, -0.004, 0.52)}
_PHALANX_JOINTS = (0.45, 0.75)  # joints 2 and 3 along the knuckle-to-tip line; the tip is an extra bead
_THUMB_BASE = (0.10, -0.006, 0.012)  # (hand lengths out along x, y in H, z in H) from the wrist
_THUMB_SEGMENTS = (0.30, 0.22, 0.20)  # hand lengths: thumb1->2, 2->3, 3->tip, direction (+-1, 0, 1)/sqrt 2
# Bead radii (fractions of H).
_R_BODY, _R_TOE, _R_FACE, _R_HAND = 0.010, 0.006, 0.004, 0.003
_STEP = 0.05  # 5 % per unit coefficient
_OCTAHEDRON = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
_OCTAHEDRON_FACES = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5],
                              [0, 3, 5]], dtype=np.uint32)


@dataclass(frozen=True)
class StandinConfig:
    """Parameters of the stand-in; ``version`` names the geometry recipe (only 1 exists).

    Attributes:
        version: geometry recipe version.
        height: standing height in metres for betas = 0 (floor to head top).
        num_betas: shape columns of ``shapedirs`` (>= 4: four are meaningful).
        num_expressions: expression columns (the first three are meaningful).
    """

    version: int = 1
    height: float = 1.75
    num_betas: int = 300
    num_expressions: int = 100

    def __post_init__(self):
        if self.version != 1:
            raise ValueError(f"StandinConfig.version: only version 1 exists, got {self.version}")
        if not 0.5 <= self.height <= 2.5:
            raise ValueError(f"StandinConfig.height: expected a standing height in [0.5, 2.5] m, got {self.height}")
        if self.num_betas < 4 or self.num_expressions < 0:
            raise ValueError(f"StandinConfig: expected num_betas >= 4 and num_expressions >= 0, got "
                             f"{self.num_betas}, {self.num_expressions}")


def _floor_frame_joints(height: float) -> np.ndarray:
    """(55, 3) T-pose joints with the floor at y = 0 (before the origin shift)."""
    H = height
    J = np.zeros((NUM_JOINTS, 3))
    J[PELVIS] = (0.0, _PELVIS_Y * H, 0.0)
    J[NECK] = (0.0, _NECK_Y * H, 0.0)
    for k, joint in enumerate((SPINE1, SPINE2, SPINE3), start=1):
        J[joint] = J[PELVIS] + (J[NECK] - J[PELVIS]) * k / 4
    J[HEAD] = (0.0, _HEAD_Y * H, 0.0)
    J[JAW] = np.multiply(_JAW, H)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        o = 0 if side == "left" else 1  # left/right joints are adjacent (left first) for the body
        J[LEFT_HIP + o] = (sign * _HIP_HALF_WIDTH * H, _HIP_Y * H, 0.0)
        J[LEFT_KNEE + o] = (sign * _HIP_HALF_WIDTH * H, _KNEE_Y * H, 0.0)
        J[LEFT_ANKLE + o] = (sign * _HIP_HALF_WIDTH * H, _ANKLE_Y * H, 0.0)
        J[LEFT_FOOT + o] = (sign * _HIP_HALF_WIDTH * H, _TOE_Y * H, _TOE_BASE_Z * H)
        J[LEFT_EYE + o] = (sign * _EYE[0] * H, _EYE[1] * H, _EYE[2] * H)
        J[LEFT_COLLAR + o] = (sign * _COLLAR_X * H, _COLLAR_Y * H, 0.0)
        x = _SHOULDER_HALF_WIDTH
        for joint, length in ((LEFT_SHOULDER, 0.0), (LEFT_ELBOW, _UPPER_ARM), (LEFT_WRIST, _FOREARM)):
            x += length
            J[joint + o] = (sign * x * H, _SHOULDER_Y * H, 0.0)
        wrist = J[LEFT_WRIST + o]
        for finger in FINGERS:
            j1, j2, j3 = finger_joints(side, finger)
            if finger == "thumb":
                out, dy, dz = _THUMB_BASE
                J[j1] = wrist + (sign * out * _HAND * H, dy * H, dz * H)
                direction = np.array([sign, 0.0, 1.0]) / np.sqrt(2.0)
                J[j2] = J[j1] + _THUMB_SEGMENTS[0] * _HAND * H * direction
                J[j3] = J[j2] + _THUMB_SEGMENTS[1] * _HAND * H * direction
            else:
                out, z, length = _KNUCKLE[finger]
                J[j1] = wrist + (sign * out * _HAND * H, 0.0, z * H)
                for joint, fraction in zip((j2, j3), _PHALANX_JOINTS, strict=True):
                    J[joint] = J[j1] + (sign * fraction * length * _HAND * H, 0.0, 0.0)
    return J


def _shift(config: StandinConfig) -> np.ndarray:
    """Translation floor frame -> model frame (puts the pelvis at :data:`PELVIS_POSITION`)."""
    return np.asarray(PELVIS_POSITION) - (0.0, _PELVIS_Y * config.height, 0.0)


def standin_rest_joints(config: StandinConfig = StandinConfig()) -> np.ndarray:
    """``(55, 3)`` T-pose rest joints (betas = 0) in metres, model frame: Y-up, facing +z, left = +x,
    pelvis at :data:`PELVIS_POSITION`, floor at :func:`floor_height`."""
    return _floor_frame_joints(config.height) + _shift(config)


def floor_height(config: StandinConfig = StandinConfig()) -> float:
    """Model-frame y of the floor (lowest sole vertex) for betas = 0: ``-(0.560 H + 0.35)`` m."""
    return float(_shift(config)[1])


def standing_trans(config: StandinConfig = StandinConfig()) -> np.ndarray:
    """``(3,)`` root translation that stands the zero-pose, betas = 0 stand-in on world y = 0 (Y-up):
    ``(0, 0.560 H + 0.35, 0)``, i.e. (0, 1.33, 0) m for H = 1.75 (BEAT2 ``trans`` y is 1.11-1.34)."""
    return np.array([0.0, -floor_height(config), 0.0])


@dataclass(frozen=True)
class _Bead:
    centre: np.ndarray  # (3,) floor frame
    radius: float
    joint: int  # skinning owner
    bone: tuple[int, int, float] | None = None  # (parent, child, fraction) for bone beads


def _beads(config: StandinConfig, J: np.ndarray) -> list[_Bead]:
    H = config.height
    radius = np.full(NUM_JOINTS, _R_BODY * H)
    radius[25:] = _R_HAND * H
    radius[[JAW, LEFT_EYE, RIGHT_EYE]] = _R_FACE * H
    radius[[LEFT_FOOT, LEFT_FOOT + 1]] = _R_TOE * H
    beads = [_Bead(J[j], float(radius[j]), j) for j in range(NUM_JOINTS)]  # bead j <-> joint j
    for child in range(1, NUM_JOINTS):
        parent = int(PARENTS[child])
        r = float(min(radius[parent], radius[child]))
        for fraction in (1 / 3, 2 / 3):
            beads.append(_Bead(J[parent] + fraction * (J[child] - J[parent]), r, parent, (parent, child, fraction)))
    sole = _R_TOE * H
    beads += [
        _Bead(np.array([0.0, H * (1.0 - _R_BODY), 0.0]), _R_BODY * H, HEAD),  # head top: highest vertex at H
        _Bead(np.multiply(_NOSE, H), _R_FACE * H, HEAD),
        _Bead(np.multiply(_CHIN, H), _R_FACE * H, JAW),
    ]
    for o in (0, 1):
        ankle, toe = J[LEFT_ANKLE + o], J[LEFT_FOOT + o]
        beads.append(_Bead(np.array([ankle[0], sole, _HEEL_Z * H]), sole, LEFT_ANKLE + o))  # heel, on the floor
        beads.append(_Bead(np.array([toe[0], sole, (_HEEL_Z + _FOOT_LENGTH) * H]), sole, LEFT_FOOT + o))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for finger in FINGERS:
            j1, j2, j3 = finger_joints(side, finger)
            if finger == "thumb":
                direction = np.array([sign, 0.0, 1.0]) / np.sqrt(2.0)
                tip = J[j3] + _THUMB_SEGMENTS[2] * _HAND * H * direction
            else:
                tip = J[j1] + (sign * _KNUCKLE[finger][2] * _HAND * H, 0.0, 0.0)
            beads.append(_Bead(tip, _R_HAND * H, j3))
    return beads


def _joint_displacements(config: StandinConfig, J: np.ndarray) -> dict[int, np.ndarray]:
    """Column -> (55, 3) joint displacement per unit coefficient, for the rigidly moved shape directions."""
    H = config.height
    shoulder = np.zeros((NUM_JOINTS, 3))
    arm = np.zeros((NUM_JOINTS, 3))
    leg = np.zeros((NUM_JOINTS, 3))
    for side, o in (("left", 0), ("right", 1)):
        sign = 1.0 if o == 0 else -1.0
        distal = [LEFT_ELBOW + o, LEFT_WRIST + o] + [j for f in FINGERS for j in finger_joints(side, f)]
        delta = _STEP * _SHOULDER_HALF_WIDTH * H
        shoulder[[LEFT_SHOULDER + o, *distal], 0] = sign * delta
        shoulder[LEFT_COLLAR + o, 0] = sign * delta / 2
        arm[distal] = _STEP * (J[distal] - J[LEFT_SHOULDER + o])
        hip_y = J[LEFT_HIP + o, 1]
        leg[LEFT_KNEE + o, 1] = _STEP * (J[LEFT_KNEE + o, 1] - hip_y)
        leg[[LEFT_ANKLE + o, LEFT_FOOT + o], 1] = _STEP * (J[LEFT_ANKLE + o, 1] - hip_y)
    return {1: shoulder, 2: arm, 3: leg}


def build_standin_arrays(config: StandinConfig = StandinConfig()) -> dict[str, np.ndarray]:
    """The stand-in model file's arrays (see the module docstring), keyed as in ``SMPLX_NEUTRAL_2020.npz``."""
    J = _floor_frame_joints(config.height)
    beads = _beads(config, J)
    centres = np.array([b.centre for b in beads])
    radii = np.array([b.radius for b in beads])
    vertices = (centres[:, None, :] + radii[:, None, None] * _OCTAHEDRON).reshape(-1, 3)
    count = vertices.shape[0]
    owner = np.repeat([b.joint for b in beads], 6)
    faces = (_OCTAHEDRON_FACES[None] + 6 * np.arange(len(beads), dtype=np.uint32)[:, None, None]).reshape(-1, 3)

    regressor = np.zeros((NUM_JOINTS, count))
    for j in range(NUM_JOINTS):
        regressor[j, 6 * j:6 * j + 6] = 1.0 / 6.0
    weights = np.zeros((count, NUM_JOINTS))
    weights[np.arange(count), owner] = 1.0

    K = config.num_betas + config.num_expressions
    shapedirs = np.zeros((count, 3, K))
    floor_point = np.array([0.0, 0.0, 0.0])  # floor under the pelvis, floor frame
    shapedirs[:, :, 0] = _STEP * (vertices - floor_point)
    for column, displacement in _joint_displacements(config, J).items():
        shapedirs[:, :, column] = _bead_field(beads, displacement)
    expressions = {0: {JAW: (0.0, -0.002, 0.0)}, 1: {LEFT_EYE: (0.0, 0.001, 0.0), RIGHT_EYE: (0.0, 0.001, 0.0)}}
    chin = len(beads) - 15  # head top, nose, chin, 2 x (heel, toe tip), 10 fingertips
    chin_moves = {0: (0.0, -0.002, 0.0), 2: (0.0, 0.0, 0.002)}
    for column in range(min(3, config.num_expressions)):
        field = np.zeros((len(beads), 3))
        for joint, move in expressions.get(column, {}).items():
            field[joint] = move
        field[chin] = chin_moves.get(column, (0.0, 0.0, 0.0))
        shapedirs[:, :, config.num_betas + column] = np.repeat(field, 6, axis=0)

    kintree = np.stack([PARENTS, np.arange(NUM_JOINTS)]).astype(np.int64)
    kintree[0, 0] = ROOT_SENTINEL
    return {
        "v_template": vertices + _shift(config),
        "shapedirs": shapedirs,
        "J_regressor": regressor,
        "kintree_table": kintree,
        "f": faces.astype(np.uint32),
        "weights": weights,
        "notice": np.array(NOTICE),
    }


def _bead_field(beads: list[_Bead], joint_displacement: np.ndarray) -> np.ndarray:
    """(6 * beads, 3) vertex displacement: joint beads and extras move rigidly with their joint, bone beads by
    linear interpolation between the bone's two joints."""
    field = np.empty((len(beads), 3))
    for i, bead in enumerate(beads):
        if bead.bone is None:
            field[i] = joint_displacement[bead.joint]
        else:
            parent, child, fraction = bead.bone
            field[i] = (1.0 - fraction) * joint_displacement[parent] + fraction * joint_displacement[child]
    return np.repeat(field, 6, axis=0)


def write_standin_body_model(
    path: str | os.PathLike[str],
    config: StandinConfig = StandinConfig(),
) -> Path:
    """Write the stand-in as an uncompressed ``.npz`` (atomically: temporary file, then rename); returns the path.

    Raises:
        ValueError: ``path`` does not end in ``.npz``.
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise ValueError(f"path: expected a file name ending in .npz (the format load_body_model reads), got {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = build_standin_arrays(config)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            np.savez(file, **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path
