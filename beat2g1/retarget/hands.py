"""Arm targets that keep the hands outside the legs: the G1's hips are wide for its shoulders.

A speaker resting the hands beside the thighs holds the wrists 15-18 cm outside the hip joints (the sample
corpus' ``hands_by_thighs`` takes, and the 5th percentile of the real BEAT2 take's low wrists).  The subject's arm
directions from the G1's shoulder pivots (10 cm narrower than its hip motors' outer faces allow for) put the
robot's hand inside its own hip and thigh hulls, and the per-frame IK then had to swing the arm round them: joint
jumps of 0.6-2.8 rad in one frame on 30 of the sample's 46 such clips.  So the targets abduct the arm first.

Geometry (pelvis frame, measured on the model at q = 0 from the self-collision filter's meshes): each leg's hulls
from the hip to the knee fill the box ``x in [x0, x1]``, ``z <= z_top`` and lateral ``l = s y <= l_out`` (``s`` = +1
left, -1 right); the hand's hull vertices ``v`` ride on ``wrist_yaw_link``.  For a frame with hand points
``h = R_p^T (w + R_w v - p)``, shoulder ``S`` (pelvis frame) and innermost hand point ``h_in`` (least ``l``), the
rigid rotation of the arm about the pelvis' forward axis through ``S`` by ``phi`` moves ``h_in`` to the lateral
``l_S + rho sin(theta + phi)``, ``rho, theta`` its polar coordinates about ``S`` (``theta`` from straight down,
outward positive).  The required angle is

    phi_raw = asin((l_out + gap - l_S) / rho) - theta                 (rad; negative: room to spare)
    phi = g_x g_z * softplus(phi_raw, softness),   capped smoothly at ``max_rad``: ``phi - softplus(phi - max_rad)``

where the gates ``g_x`` (the hand's x extent overlaps the legs') and ``g_z`` (the hand reaches below their top)
ramp from 0 to 1 over ``band_m`` with a smoothstep, so the targets stay as smooth in time as the subject's motion:
a hand in front of, behind or above the legs keeps its target.  Elbow, wrist and the three arm links' orientations
turn together.  The IK's clearance rows (:mod:`beat2g1.retarget.clearance`) still guarantee the margin exactly;
this only removes the conflict that made them swing the arm.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.robot import G1, fk
from beat2g1.robot.collision import link_meshes

#: The leg bodies whose hulls the hands are kept outside of (the feet lie far below any hand).
LEG_LINKS = ("hip_pitch_link", "hip_roll_link", "hip_yaw_link", "knee_link")
HAND_LINK = "wrist_yaw_link"
#: Directions whose extreme hull vertices stand for a hand (:func:`support_points`).
SUPPORT_DIRECTIONS = 512


@dataclass(frozen=True)
class HandLegSpec:
    """How far the arm targets keep the hands outside the legs.

    Attributes:
        gap_m: lateral gap kept between the hand's and the legs' hulls (m): twice the clearance rows' margin
            and more, because the legs turn under a resting hand when a foot steps (the box is the legs at q = 0).
            Measured on 16 of the sample's clean hands-by-thighs clips: with 1.5 cm the stepping leg still pushed
            the hand and one clip's arm swung 1.0 rad in a frame; with 3 cm the largest one-frame joint change was
            0.47 rad with 3 cm ramps (the others 0.15-0.29), and with 6 cm ramps 0.15-0.30 on all 16, as on clips
            without the trait (0.12-0.19).
        band_m: width of the gates' ramps (m): a hand sweeping past the front of the thigh at 1 m/s turns the arm
            out at most ``1.5 phi / band_m`` = 25 phi rad/s.
        softness_rad: softness of the required angle's softplus (rad).
        max_rad: the abduction added is capped (smoothly) at this angle (rad).
    """

    gap_m: float = 0.03
    band_m: float = 0.06
    softness_rad: float = 0.02
    max_rad: float = 0.6


@dataclass(frozen=True)
class HandLegGeometry:
    """``leg_box (2, 3, 2)``: each leg's hulls' x, lateral ``s y`` and z ranges in the pelvis frame at q = 0
    (left, right; m); ``hand_points``: each hand's hull support points ``(V, 3)`` (:func:`support_points`) in its
    ``wrist_yaw_link`` frame (m)."""

    leg_box: np.ndarray
    hand_points: tuple[np.ndarray, np.ndarray]

    @classmethod
    @functools.lru_cache(maxsize=4)
    def of(cls, robot: G1) -> HandLegGeometry:
        poses = fk(np.zeros((1, 3)), [[1.0, 0.0, 0.0, 0.0]], np.zeros((1, 29)), robot, sole_points=False)
        pelvis = robot.body_index("pelvis")
        rotations, positions = poses.rotations[0], poses.positions[0]
        boxes, hands = [], []
        for sign, side in ((1.0, "left"), (-1.0, "right")):
            legs = {robot.body_index(f"{side}_{link}") for link in LEG_LINKS}
            hand = robot.body_index(f"{side}_{HAND_LINK}")
            meshes = [mesh for mesh in link_meshes(robot) if mesh.body in legs]
            points = np.concatenate([m.hull_vertices @ rotations[m.body].T + positions[m.body] for m in meshes])
            points = (points - positions[pelvis]) @ rotations[pelvis]
            points[:, 1] *= sign
            boxes.append(np.stack([points.min(axis=0), points.max(axis=0)], axis=1))
            hulls = [m.hull_vertices for m in link_meshes(robot) if m.body == hand]
            hands.append(support_points(np.concatenate(hulls)))
        return cls(np.stack(boxes), (hands[0], hands[1]))


def support_points(points: np.ndarray, directions: int = SUPPORT_DIRECTIONS) -> np.ndarray:
    """The points of ``points (V, 3)`` farthest along each of ``directions`` unit vectors spread evenly over the
    sphere (a Fibonacci lattice), without repeats: a few hundred of a hull's thousands of vertices, whose extreme
    along any direction is within ``r (1 - cos(a / 2))`` of the hull's own (``r`` the points' radius, ``a`` the
    lattice spacing, ``sqrt(4 pi / directions)`` rad: under 1 mm at 512 for the G1's hands, whose hulls reach 18 cm
    from the wrist_yaw_link origin; measured 0.7 mm at most over 2,000 random directions)."""
    k = np.arange(directions) + 0.5
    z = 1.0 - 2.0 * k / directions
    ring = np.sqrt(1.0 - z * z)
    angle = np.pi * (1.0 + np.sqrt(5.0)) * k
    lattice = np.column_stack([ring * np.cos(angle), ring * np.sin(angle), z])
    return points[np.unique((points @ lattice.T).argmax(axis=0))]


def softplus(x: np.ndarray, softness: float) -> np.ndarray:
    """Smooth ``max(x, 0)``: ``softness * log(1 + exp(x / softness))``."""
    return softness * np.logaddexp(0.0, np.asarray(x) / softness)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def abduction(shoulder: np.ndarray, wrist: np.ndarray, hand_rotation: np.ndarray, pelvis: np.ndarray,
              pelvis_rotation: np.ndarray, geometry: HandLegGeometry, side: int, spec: HandLegSpec) -> np.ndarray:
    """``(T,)`` the abduction (rad, >= 0) that keeps hand ``side`` (0 left, 1 right) outside its leg (module
    docstring), from the world-frame targets: shoulder pivot and wrist ``(T, 3)``, hand orientation ``(T, 3, 3)``,
    pelvis position ``(T, 3)`` and orientation ``(T, 3, 3)``."""
    sign = 1.0 if side == 0 else -1.0
    (x0, x1), (_, l_out), (_, z_top) = geometry.leg_box[side]
    # Row vectors: x_pelvis = (x_world - p) R_p, x_world = w + v R_w^T, so x_pelvis = v (R_w^T R_p) + (w - p) R_p:
    # the rotations are composed once per frame, not applied one after the other to each of the ~400 points.
    hand = (geometry.hand_points[side] @ (np.swapaxes(hand_rotation, 1, 2) @ pelvis_rotation)
            + (wrist - pelvis)[:, None] @ pelvis_rotation)
    hand[..., 1] *= sign
    pivot = ((shoulder - pelvis)[:, None] @ pelvis_rotation)[:, 0]
    pivot[:, 1] *= sign
    inner = hand[np.arange(len(hand)), hand[..., 1].argmin(axis=1)]
    lateral, down = inner[:, 1] - pivot[:, 1], pivot[:, 2] - inner[:, 2]
    rho = np.maximum(np.hypot(lateral, down), 1e-6)
    needed = np.arcsin(np.clip((l_out + spec.gap_m - pivot[:, 1]) / rho, -1.0, 1.0)) - np.arctan2(lateral, down)
    gap, band = spec.gap_m, spec.band_m
    overlap = np.minimum(hand[..., 0].max(axis=1) - (x0 - gap), (x1 + gap) - hand[..., 0].min(axis=1))
    gate = _smoothstep(overlap / band) * _smoothstep((z_top + gap - hand[..., 2].min(axis=1)) / band)
    soft = softplus(needed, spec.softness_rad)
    return gate * (soft - softplus(soft - spec.max_rad, spec.softness_rad))


def abduct(points: dict[str, np.ndarray], rotations: dict[str, np.ndarray], pelvis_rotation: np.ndarray,
           geometry: HandLegGeometry, spec: HandLegSpec) -> None:
    """Turn each arm's targets (``{side}_elbow``/``_wrist`` in ``points``, ``{side}_shoulder``/``_elbow``/``_wrist``
    in ``rotations``; the shoulder pivot ``{side}_shoulder`` stays) about the pelvis' forward axis through the
    shoulder by :func:`abduction`, in place."""
    forward = pelvis_rotation[:, :, 0]
    for side, name in enumerate(("left", "right")):
        angle = abduction(points[f"{name}_shoulder"], points[f"{name}_wrist"], rotations[f"{name}_wrist"],
                          points["pelvis"], pelvis_rotation, geometry, side, spec)
        turn = Rotation.from_rotvec(forward * ((1.0 if side == 0 else -1.0) * angle)[:, None]).as_matrix()
        shoulder = points[f"{name}_shoulder"]
        for joint in ("elbow", "wrist"):
            points[f"{name}_{joint}"] = shoulder + np.einsum("tij,tj->ti", turn, points[f"{name}_{joint}"] - shoulder)
        for joint in ("shoulder", "elbow", "wrist"):
            rotations[f"{name}_{joint}"] = turn @ rotations[f"{name}_{joint}"]
