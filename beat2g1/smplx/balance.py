"""The subject's own balance: its centre of mass and ZMP against its own feet, from its body model and joints.

Mass.  The body is split into de Leva's (1996, "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", J. Biomech. 29(9), table 4, males) 16 segments (:data:`SEGMENTS`), each with its mass fraction of the
body ``m_s``.  Where a segment's mass sits comes from the body model's mesh when it has faces and skinning weights
(SMPL-X files and the stand-in do):

* every vertex belongs to the skeleton joint with its largest skinning weight, every face to the joint most of
  its three vertices belong to (ties: its first vertex's); a joint's faces are its *part* (the thigh is the
  hip joint's part: the vertices the hip's rotation carries); the parts of a segment are :data:`SEGMENT_JOINTS`;
* a part's faces are not a closed surface (it is cut where it meets its neighbours), so each cut is closed by a
  fan of triangles from every cut edge to the cut's centre ``k`` (the mean of the cut edges' end points; the
  neighbour gets the same fan, reversed, so the parts' volumes add up to the mesh's); holes of the mesh itself
  (edges without a twin) are closed the same way, with one centre per part;
* the part's volume and volume centroid (uniform density) by signed tetrahedra on the origin: for a closed,
  consistently oriented surface of triangles ``(a, b, c)``,
  ``V = sum a . (b x c) / 6`` and ``C = sum (a . (b x c) / 6) (a + b + c) / 4 / V`` (m^3, m);
* the segment's mass is shared by its parts in proportion to their volumes (uniform density within a segment;
  de Leva's fractions across segments), and each part's centroid is held as a fixed offset
  ``o_q = C_q - J_q`` from its joint at rest (Y-up model axes, m), for the clip's betas.

So per frame the part points are ``x_q = p_j(q) + G_j(q) o_q``: they move rigidly with their joint's world
rotation ``G`` (the Z-up ``G' = R G`` of :mod:`beat2g1.smplx.kinematics` carries the Y-up offsets: ``R (p + G o) =
p' + G' o``).  Volume centroids, not vertex means: SMPL-X's vertices are denser on the face and hands than on the
trunk, and a part's vertex mean lies on its surface's mean, not in its volume.  A model without faces or weights
falls back to de Leva's CoM positions along the segment between two SMPL-X joints (:data:`SEGMENTS`'s last
column; SMPL-X's spine joints lie towards the back, so that puts the trunk's mass too far back).

Per frame:

* centre of mass ``c = sum_q m_q x_q / sum_q m_q``;
* ZMP on the floor ``z = z0`` from the parts as point masses (their rotational inertia left out):
  ``x_zmp = sum_q m_q ((z_q'' + g) x_q - x_q'' (z_q - z0)) / sum_q m_q (z_q'' + g)`` (and ``y`` alike), with
  accelerations by the same Savitzky-Golay filter as the robot's (:class:`beat2g1.dynamics.DynamicsConfig`);
* the support polygon: the convex hull of the soles of the feet the subject has planted
  (:mod:`beat2g1.retarget.contacts`); a sole is a rectangle carried rigidly by the ankle joint, spanning the
  body model's rest-pose sole vertices (the feet's vertices within ``SOLE_HEIGHT_M`` of the floor) along the
  foot, and across it as well where they span at least ``MIN_SOLE_BREADTH`` of the anthropometric breadth
  ``FOOT_BREADTH`` times the length (a real sole), else that breadth centred on them (the stand-in's sole is a
  2 cm strip of beads);
* signed margins (m, positive inside) of the CoM and ZMP to it (:mod:`beat2g1.dynamics.support`).

These are the evidence behind the robot's balance thresholds: what a person's own motion does under the same rule.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from beat2g1.dynamics.support import support_margin, support_margins
from beat2g1.smplx.kinematics import JointPoses
from beat2g1.smplx.model import BodyModel, rest_joints
from beat2g1.smplx.skeleton import FINGERS, JOINT_NAMES, NUM_JOINTS, finger_joints

GRAVITY = 9.81
#: Rest-pose vertices this close to the floor form a sole (m).
SOLE_HEIGHT_M = 0.015
#: Foot breadth over foot length (ANSUR II, US Army 2012: 10.0 / 26.9 cm for men, 9.0 / 24.4 cm for women).
FOOT_BREADTH = 0.37
#: Sole vertices spanning less than this share of ``FOOT_BREADTH`` times the foot's length across it are not a
#: whole sole (the stand-in's): the sole is then given the anthropometric breadth.
MIN_SOLE_BREADTH = 0.5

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


#: Each segment's parts: the SMPL-X joints whose skinned vertices are its flesh (a joint's vertices move with its
#: rotation, so the thigh is the hip joint's).  de Leva's head runs from the vertex to the cervicale, so it holds
#: the neck; the upper trunk (cervicale to xiphion) holds the collars; every joint belongs to one segment.
SEGMENT_JOINTS: dict[str, tuple[str, ...]] = {
    "head": ("neck", "head", "jaw", "left_eye_smplhf", "right_eye_smplhf"),
    "upper_trunk": ("spine3", "left_collar", "right_collar"),
    "mid_trunk": ("spine1", "spine2"),
    "lower_trunk": ("pelvis",),
    **{f"{s}_{name}": tuple(f"{s}_{j}" for j in joints) for s in ("left", "right") for name, joints in (
        ("upper_arm", ("shoulder",)), ("forearm", ("elbow",)), ("thigh", ("hip",)), ("shank", ("knee",)),
        ("foot", ("ankle", "foot")))},
    **{f"{s}_hand": (f"{s}_wrist", *(JOINT_NAMES[j] for f in FINGERS for j in finger_joints(s, f)))
       for s in ("left", "right")},
}


@dataclass(frozen=True)
class SubjectBalance:
    """Per frame: the subject's centre of mass ``com_m (T, 3)`` and ZMP on the floor ``zmp_m (T, 2)`` (m, Z-up
    world), their signed margins to the support polygon (m, + inside; ``-inf`` with no foot planted), the CoM's
    margin to the hull of both soles whatever they touch (``com_feet_margin_m``: independent of the contact labels,
    which on real takes call a foot that still bears weight lifted), and the shares of frames with each outside."""

    com_m: np.ndarray
    zmp_m: np.ndarray
    com_margin_m: np.ndarray
    zmp_margin_m: np.ndarray
    com_feet_margin_m: np.ndarray

    @property
    def com_outside_share(self) -> float:
        return float(np.mean(self.com_margin_m < 0.0)) if self.com_margin_m.size else 0.0

    @property
    def zmp_outside_share(self) -> float:
        return float(np.mean(~(self.zmp_margin_m >= 0.0))) if self.zmp_margin_m.size else 0.0


@dataclass(frozen=True)
class MassParts:
    """The subject's mass as ``Q`` point masses carried by joints (module docstring), for one set of betas: point
    ``q`` is ``x_q = p_a + w_q (p_b - p_a) + G_a o_q`` for its joint ``a``, a second joint ``b`` and a fraction
    ``w_q`` along the way to it (0 for the mesh's parts: ``p_a + G_a o_q``; de Leva's fraction along the segment,
    with ``o_q = 0``, for the fallback).

    Attributes:
        joints: ``(Q,)`` the joint ``a`` carrying each point.
        distal: ``(Q,)`` the joint ``b``.
        along: ``(Q,)`` the fraction ``w``.
        offsets: ``(Q, 3)`` the offset ``o`` from joint ``a`` at rest (m, Y-up model axes).
        masses: ``(Q,)`` its share of the body's mass (de Leva's segment fraction, split by part volume).
        segments: ``(Q,)`` the index of its segment in :data:`SEGMENTS`.
        method: ``"mesh volume"``, or the fallback used, and why.
    """

    joints: np.ndarray
    distal: np.ndarray
    along: np.ndarray
    offsets: np.ndarray
    masses: np.ndarray
    segments: np.ndarray
    method: str

    def points(self, human: JointPoses) -> np.ndarray:
        """``(T, Q, 3)`` the points in the frames of ``human`` (m)."""
        base = human.positions[:, self.joints]
        return (base + self.along[:, None] * (human.positions[:, self.distal] - base)
                + np.einsum("tqij,qj->tqi", human.rotations[:, self.joints], self.offsets))


def part_volumes(vertices: np.ndarray, faces: np.ndarray, face_part: np.ndarray, parts: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``(parts,)`` volumes (m^3) and ``(parts, 3)`` volume centroids (m) of a triangle mesh cut into parts.

    ``face_part (F,)`` gives each face's part (``0 <= face_part < parts``).  Every part is closed by fans from
    its cut edges (a half-edge ``u -> v`` whose twin ``v -> u`` lies in another part) to the mean point of that
    cut, and from its open edges (no twin) to the mean point of its own open edges; then the signed tetrahedra
    on the origin give the volume and centroid (module docstring).  Fans of both sides of a cut cancel, so the
    parts' volumes sum to the mesh's.  Volumes are signed by the faces' orientation (negative for inward
    normals); a part without faces has volume 0 and a NaN centroid.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    label = np.asarray(face_part, dtype=np.int64)
    n = len(v)
    tail, head = f.reshape(-1), f[:, [1, 2, 0]].reshape(-1)         # half-edges u -> v, three per face
    owner = np.repeat(label, 3)
    key, twin_key = tail * n + head, head * n + tail
    order = np.argsort(key, kind="stable")
    found = np.clip(np.searchsorted(key[order], twin_key), 0, len(key) - 1)
    has_twin = key[order][found] == twin_key
    other = np.where(has_twin, owner[order][found], -1)             # the twin's part, -1 for an open edge
    cut = other != owner
    # One fan centre per cut (the unordered pair of parts), or per part for its open edges.
    low, high = np.minimum(owner, other), np.maximum(owner, other)
    group = np.where(other >= 0, low * (parts + 1) + high, (parts + 1) ** 2 + owner)
    _, which = np.unique(group[cut], return_inverse=True)
    ends = v[tail[cut]] + v[head[cut]]
    centre = np.stack([np.bincount(which, ends[:, d]) for d in range(3)], 1) / (2.0 * np.bincount(which))[:, None]
    # The part's faces, then its fans: triangle (v, u, k) closes the hole along u -> v.
    a = np.concatenate([v[f[:, 0]], v[head[cut]]])
    b = np.concatenate([v[f[:, 1]], v[tail[cut]]])
    c = np.concatenate([v[f[:, 2]], centre[which]])
    part = np.concatenate([label, owner[cut]])
    six = np.einsum("ki,ki->k", a, np.cross(b, c))                   # 6 x signed tetrahedron volume
    volume = np.bincount(part, six, minlength=parts) / 6.0
    moment = np.stack([np.bincount(part, six * (a + b + c)[:, d], minlength=parts) for d in range(3)], 1) / 24.0
    with np.errstate(invalid="ignore", divide="ignore"):
        return volume, moment / volume[:, None]


def _vertices(model: BodyModel, betas: tuple[float, ...]) -> np.ndarray:
    """``(V, 3)`` rest vertices for ``betas`` (Y-up model frame, m)."""
    n = min(len(betas), model.num_betas)
    return model.v_template + model.shapedirs[:, :, :n] @ np.asarray(betas[:n])


@functools.lru_cache(maxsize=8)
def mass_parts(model: BodyModel, betas: tuple[float, ...]) -> MassParts:
    """The subject's point masses for ``betas`` (module docstring): one per joint that owns faces, from the mesh's
    volumes where the model has faces and skinning weights and every segment's parts enclose a positive volume;
    de Leva's points between joints otherwise."""
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    segment_of = np.empty(NUM_JOINTS, dtype=np.int64)
    for s, (name, *_) in enumerate(SEGMENTS):
        segment_of[[index[j] for j in SEGMENT_JOINTS[name]]] = s
    fractions = np.array([m for *_, m, _ in SEGMENTS])
    reason = "the model file has no faces or skinning weights"
    if model.faces is not None and model.weights is not None and len(model.faces):
        vertices = _vertices(model, betas)
        joints = rest_joints(model, np.asarray(betas[:model.num_betas]))
        owner = np.argmax(model.weights, axis=1)[model.faces]         # (F, 3) joint of each corner
        # Majority of the three corners; with three different joints, the first corner's.
        face_joint = np.where(owner[:, 1] == owner[:, 2], owner[:, 1], owner[:, 0])
        volume, centroid = part_volumes(vertices, model.faces, face_joint, NUM_JOINTS)
        volume = volume * np.sign(volume.sum())                       # inward-facing meshes: flip the sign
        in_segment = np.bincount(segment_of, np.maximum(volume, 0.0), minlength=len(SEGMENTS))
        keep = volume > 0.0
        if np.all(in_segment > 0.0):
            kept = np.flatnonzero(keep)
            share = volume[kept] / in_segment[segment_of[kept]]
            return MassParts(kept, kept, np.zeros(len(kept)), centroid[kept] - joints[kept],
                             fractions[segment_of[kept]] * share, segment_of[kept], "mesh volume")
        missing = [SEGMENTS[s][0] for s in np.flatnonzero(in_segment <= 0.0)]
        reason = f"the mesh encloses no volume for {', '.join(missing)}"
    proximal = np.array([index[a] for _, a, _, _, _ in SEGMENTS])
    distal = np.array([index[b] for _, _, b, _, _ in SEGMENTS])
    along = np.array([at for *_, at in SEGMENTS])
    return MassParts(proximal, distal, along, np.zeros((len(SEGMENTS), 3)), fractions, np.arange(len(SEGMENTS)),
                     f"de Leva between joints ({reason})")


@functools.lru_cache(maxsize=8)
def _soles(model: BodyModel, betas: tuple[float, ...]) -> np.ndarray:
    """``(2, 4, 3)`` the corners of the left and right sole in their ankle joints' frames (SMPL-X's canonical axes:
    x left, y up, z forward), for ``betas``: from heel to toe as far as the foot's rest-pose vertices within
    ``SOLE_HEIGHT_M`` of the floor reach, and across as far as they reach if that is at least
    ``MIN_SOLE_BREADTH`` of ``FOOT_BREADTH`` times the length, else that breadth centred on them (a mesh's sole
    vertices need not span the foot's breadth: the stand-in's are a 2 cm strip).  A foot's vertices are those
    skinned to its ankle or toe joint where the model has weights, those on its side of the midline otherwise."""
    vertices = _vertices(model, betas)
    joints = rest_joints(model, np.asarray(betas[:model.num_betas]))
    low = vertices[:, 1] < vertices[:, 1].min() + SOLE_HEIGHT_M
    owner = np.argmax(model.weights, axis=1) if model.weights is not None else None
    corners = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        ankle = JOINT_NAMES.index(f"{side}_ankle")
        if owner is not None:
            foot = np.isin(owner, [ankle, JOINT_NAMES.index(f"{side}_foot")])
        else:
            foot = sign * vertices[:, 0] > 0.0
        local = vertices[low & foot] - joints[ankle]
        back, front, height = local[:, 2].min(), local[:, 2].max(), local[:, 1].mean()
        left, right = local[:, 0].max(), local[:, 0].min()
        breadth = FOOT_BREADTH * (front - back)
        if left - right < MIN_SOLE_BREADTH * breadth:
            middle = 0.5 * (left + right)
            left, right = middle + 0.5 * breadth, middle - 0.5 * breadth
        corners.append([[x, height, z] for x in (right, left) for z in (back, front)])
    return np.array(corners)


def subject_balance(model: BodyModel, betas: np.ndarray, human: JointPoses, planted: np.ndarray, floor: float,
                    fps: float, window: int = 7, order: int = 3) -> SubjectBalance:
    """The subject's balance (module docstring) over ``T`` frames of joint poses ``human`` (Z-up), with its
    ``planted (T, 2)`` feet and ``floor`` height (m); ``window``/``order``: the Savitzky-Golay filter of the
    accelerations."""
    key = tuple(np.asarray(betas, dtype=np.float64).tolist())
    parts = mass_parts(model, key)
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    P = human.positions
    masses = parts.masses
    points = parts.points(human)                                              # (T, Q, 3)
    com = np.einsum("s,tsi->ti", masses, points) / masses.sum()
    frames = len(P)
    if frames > order + 1:
        width = min(window, frames if frames % 2 else frames - 1)
        acceleration = savgol_filter(points, width, min(order, width - 1), deriv=2, delta=1.0 / fps, axis=0)
    else:
        acceleration = np.zeros_like(points)
    lift = acceleration[..., 2] + GRAVITY                                     # (T, Q)
    force = np.einsum("s,ts->t", masses, lift)
    zmp = np.stack([np.einsum("s,ts->t", masses, lift * points[..., d] - acceleration[..., d]
                              * (points[..., 2] - floor)) for d in range(2)], axis=1) / force[:, None]
    outline = _soles(model, key)                                              # (2, 4, 3) Y-up rest offsets
    feet = [index["left_ankle"], index["right_ankle"]]
    # The Z-up rotation G' = R G of a joint carries its Y-up rest offsets: p' + G' o (module docstring).
    soles = P[:, feet, None] + np.einsum("tfij,fnj->tfni", human.rotations[:, feet], outline)  # (T, 2, 4, 3)
    count = outline.shape[1]
    active = np.repeat(np.asarray(planted, dtype=bool), count, axis=1)                          # (T, 2N)
    corners = soles[..., :2].reshape(frames, 2 * count, 2)
    margins = support_margins(corners, active, np.stack([com[:, :2], zmp], 1))
    zmp_margin = np.where(force > 0.0, margins[:, 1], -np.inf)    # a subject that would have to pull on the floor
    feet = support_margin(corners, np.ones_like(active), com[:, :2])
    return SubjectBalance(com, zmp, margins[:, 0], zmp_margin, feet)
