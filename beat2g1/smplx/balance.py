"""The subject's own balance: its centre of mass and ZMP against its own feet, from the SMPL-X joints.

The body is split into de Leva's (1996, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
J. Biomech. 29(9), table 4, males) 16 segments between SMPL-X joints (:data:`SEGMENTS`: mass fraction of the body
and centre-of-mass position along the segment from its proximal joint; the trunk in three parts, the head at the
head joint).  Per frame:

* centre of mass ``c = sum_i m_i p_i``;
* ZMP on the floor ``z = z0`` from the segments as point masses (their rotational inertia left out):
  ``x_zmp = sum_i m_i ((z_i'' + g) x_i - x_i'' (z_i - z0)) / sum_i m_i (z_i'' + g)`` (and ``y`` alike), with
  accelerations by the same Savitzky-Golay filter as the robot's (:class:`beat2g1.dynamics.DynamicsConfig`);
* the support polygon: the convex hull of the soles of the feet the subject has planted
  (:mod:`beat2g1.retarget.contacts`); a sole is a rectangle carried rigidly by the ankle joint, as long as the body
  model's rest-pose vertices within ``SOLE_HEIGHT_M`` of the floor reach and ``FOOT_BREADTH`` times as wide;
* signed margins (m, positive inside) of the CoM and ZMP to it (:mod:`beat2g1.dynamics.support`).

These are the evidence behind the robot's balance thresholds: what a person's own motion does under the same rule.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from beat2g1.dynamics.support import support_margins
from beat2g1.smplx.kinematics import Y_UP_TO_Z_UP, JointPoses
from beat2g1.smplx.model import BodyModel
from beat2g1.smplx.skeleton import JOINT_NAMES

GRAVITY = 9.81
#: Rest-pose vertices this close to the floor form a sole (m).
SOLE_HEIGHT_M = 0.015
#: Foot breadth over foot length (ANSUR II, US Army 2012: 10.0 / 26.9 cm for men, 9.0 / 24.4 cm for women).
FOOT_BREADTH = 0.37

#: (segment, proximal joint, distal joint, mass fraction, centre of mass from proximal, as a fraction), de Leva 1996.
SEGMENTS: tuple[tuple[str, str, str, float, float], ...] = (
    ("head", "neck", "head", 0.0694, 1.0),
    ("upper_trunk", "spine3", "neck", 0.1596, 0.5),
    ("mid_trunk", "spine1", "spine3", 0.1633, 0.5),
    ("lower_trunk", "pelvis", "spine1", 0.1117, 0.5),
    *((f"{s}_{name}", f"{s}_{a}", f"{s}_{b}", mass, at) for s in ("left", "right") for name, a, b, mass, at in (
        ("upper_arm", "shoulder", "elbow", 0.0271, 0.5772), ("forearm", "elbow", "wrist", 0.0162, 0.4574),
        ("hand", "wrist", "middle1", 0.0061, 0.79), ("thigh", "hip", "knee", 0.1416, 0.4095),
        ("shank", "knee", "ankle", 0.0433, 0.4459), ("foot", "ankle", "foot", 0.0137, 0.4415))),
)


@dataclass(frozen=True)
class SubjectBalance:
    """Per frame: the subject's centre of mass ``com_m (T, 3)`` and ZMP on the floor ``zmp_m (T, 2)`` (m, Z-up
    world), their signed margins to the support polygon (m, + inside; ``-inf`` with no foot planted), and the
    shares of frames with each outside."""

    com_m: np.ndarray
    zmp_m: np.ndarray
    com_margin_m: np.ndarray
    zmp_margin_m: np.ndarray

    @property
    def com_outside_share(self) -> float:
        return float(np.mean(self.com_margin_m < 0.0)) if self.com_margin_m.size else 0.0

    @property
    def zmp_outside_share(self) -> float:
        return float(np.mean(~(self.zmp_margin_m >= 0.0))) if self.zmp_margin_m.size else 0.0


@functools.lru_cache(maxsize=8)
def _soles(model: BodyModel, betas: tuple[float, ...]) -> np.ndarray:
    """``(2, 4, 3)`` the corners of the left and right sole in their ankle joints' frames (SMPL-X's canonical axes:
    x left, y up, z forward), for ``betas``: from heel to toe as far as the body model's rest-pose vertices within
    ``SOLE_HEIGHT_M`` of the floor reach along the foot, ``FOOT_BREADTH`` times that length wide (a mesh's sole
    vertices need not span the foot's breadth: the stand-in's are a 2 cm strip)."""
    n = min(len(betas), model.num_betas)
    vertices = model.v_template + model.shapedirs[:, :, :n] @ np.asarray(betas[:n])
    joints = model.j_regressor @ vertices
    low = vertices[:, 1] < vertices[:, 1].min() + SOLE_HEIGHT_M
    corners = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        local = vertices[low & (sign * vertices[:, 0] > 0.0)] - joints[JOINT_NAMES.index(f"{side}_ankle")]
        back, front, height = local[:, 2].min(), local[:, 2].max(), local[:, 1].mean()
        half = 0.5 * FOOT_BREADTH * (front - back)
        corners.append([[x, height, z] for x in (-half, half) for z in (back, front)])
    return np.array(corners)


def subject_balance(model: BodyModel, betas: np.ndarray, human: JointPoses, planted: np.ndarray, floor: float,
                    fps: float, window: int = 7, order: int = 3) -> SubjectBalance:
    """The subject's balance (module docstring) over ``T`` frames of Z-up joint poses ``human``, with its ``planted
    (T, 2)`` feet and ``floor`` height (m); ``window``/``order``: the Savitzky-Golay filter of the accelerations."""
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    P = human.positions
    masses = np.array([m for *_, m, _ in SEGMENTS])
    points = np.stack([P[:, index[a]] + at * (P[:, index[b]] - P[:, index[a]]) for _, a, b, _, at in SEGMENTS], 1)
    com = np.einsum("s,tsi->ti", masses, points) / masses.sum()
    frames = len(P)
    if frames > order + 1:
        width = min(window, frames if frames % 2 else frames - 1)
        acceleration = savgol_filter(points, width, min(order, width - 1), deriv=2, delta=1.0 / fps, axis=0)
    else:
        acceleration = np.zeros_like(points)
    lift = acceleration[..., 2] + GRAVITY                                     # (T, S)
    force = np.einsum("s,ts->t", masses, lift)
    zmp = np.stack([np.einsum("s,ts->t", masses, lift * points[..., d] - acceleration[..., d]
                              * (points[..., 2] - floor)) for d in range(2)], axis=1) / force[:, None]
    outline = _soles(model, tuple(np.asarray(betas, dtype=np.float64).tolist())) @ Y_UP_TO_Z_UP.T   # Z-up rest
    ankles = np.stack([P[:, index["left_ankle"]], P[:, index["right_ankle"]]], axis=1)          # (T, 2, 3)
    rotations = np.stack([human.rotations[:, index["left_ankle"]], human.rotations[:, index["right_ankle"]]], 1)
    # The Z-up rotation G' = R G of a joint carries its rest offsets R v: the corners' rest offsets, turned by G.
    soles = ankles[:, :, None] + np.einsum("tfij,fnj->tfni", rotations @ Y_UP_TO_Z_UP.T, outline)  # (T, 2, 4, 3)
    count = outline.shape[1]
    active = np.repeat(np.asarray(planted, dtype=bool), count, axis=1)                          # (T, 2N)
    margins = support_margins(soles[..., :2].reshape(frames, 2 * count, 2), active, np.stack([com[:, :2], zmp], 1))
    zmp_margin = np.where(force > 0.0, margins[:, 1], -np.inf)    # a subject that would have to pull on the floor
    return SubjectBalance(com, zmp, margins[:, 0], zmp_margin)
