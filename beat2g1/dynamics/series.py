"""Per-frame physical feasibility of one G1 clip: CoM and ZMP margins to the support polygon, torques.

For each frame ``t`` of a clip (pinocchio model of :mod:`beat2g1.dynamics.model`):

* ``v_t, a_t``: local Savitzky–Golay differences on the configuration manifold
  (:mod:`beat2g1.dynamics.derivatives`, window and order in :class:`DynamicsConfig`).
* Required external wrench: the floating-base part of ``rnea(q_t, v_t, a_t)`` (gravity included), a
  force ``f`` and moment ``n`` in the base frame at the base origin; in the world frame about the
  origin ``F = R_b f``, ``N = R_b n + p_b x F``.
* ZMP on the ground ``z = 0``: ``(-N_y / F_z, N_x / F_z)`` (m).  ``F_z <= 0`` means the motion needs a
  pulling floor (``pulling``); the ZMP margin is then ``-inf``.
* CoM: ``sum_b m_b (p_b + R_b c_b) / M`` from the clip's forward kinematics (equal to
  ``pinocchio.centerOfMass``); its ground projection.
* Feet in contact: the toolkit's detector (:func:`beat2g1.motion.contact.contact_mask`) on the sole points.
* Margins: signed distance (m, + inside) of the CoM projection and of the ZMP to the convex hull of the
  soles of the feet in contact (:mod:`beat2g1.dynamics.support`); ``-inf`` with no foot in contact.  A
  sole is its rectangle: the bounding box, in the foot frame, of the toolkit's sole points (the same
  rectangle bounds the centre of pressure in the QP).  For the G1 (18.6 x 5.3 cm) it exceeds the
  capsule outline only at its four corners (:func:`sole_rectangle_excess_m`: 1.3 cm), and four corners per
  foot keep the exact margin vectorised at tens of thousands of frames per second.
* Torques: ``tau = rnea(q, v, a) - J_c^T w`` with the foot wrenches ``w`` of the QP split
  (:mod:`beat2g1.dynamics.wrench`, friction ``mu`` in the config); frames with no foot in contact get
  ``w = 0``.  ``J_c^T w`` is the moment of each foot's wrench about the hinges between the pelvis and
  that foot (:func:`beat2g1.dynamics.wrench.contact_joint_torques`), so rnea runs once per frame.
  Ratios ``|tau_j| / tau_max_j`` and ``|v_j| / v_max_j`` against the motor table
  (:mod:`beat2g1.dynamics.motors`); NaN for a joint without a motor in the table.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

from beat2g1.dynamics.derivatives import cutoff_hz, tangent_derivatives
from beat2g1.dynamics.model import DynamicsModel, dynamics_model
from beat2g1.dynamics.motors import MOTOR_SOURCE, motor_limits
from beat2g1.dynamics.support import hull_vertices, support_margin, support_margins
from beat2g1.dynamics.wrench import contact_joint_torques, foot_constraints, split_wrenches, wrench_maps
from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import ContactDetector, contact_mask
from beat2g1.robot import G1, BodyPoses, fk, load_g1
from beat2g1.robot.jacobians import centre_of_mass
from beat2g1.rotations import quat_wxyz_to_matrix


@dataclass(frozen=True)
class DynamicsConfig:
    """How the physical series are computed (version 1).

    Attributes:
        window_frames: Savitzky–Golay window of the differences (frames; 7 at 30 fps = 0.23 s).
        polynomial_order: its polynomial degree; with 7 frames and order 3 the smoother's -3 dB cut-off is
            :meth:`cutoff_hz` (4.8 Hz at 30 fps), above co-speech gesture content (< 3 Hz) and
            below the 30 fps noise that a second difference amplifies ~900x.
        friction_mu: Coulomb friction coefficient of the soles (rubber on a floor: 0.7-1.0; 0.8).
        contact: the foot-contact detector (the one of the foot-contact filter and C-Slide).
    """

    version: int = 1
    window_frames: int = 7
    polynomial_order: int = 3
    friction_mu: float = 0.8
    contact: ContactDetector = field(default_factory=ContactDetector)

    def __post_init__(self) -> None:
        if self.window_frames < 3 or self.window_frames % 2 == 0:
            raise ValueError(f"DynamicsConfig.window_frames: expected an odd number >= 3, got {self.window_frames}")
        if not 2 <= self.polynomial_order < self.window_frames:
            raise ValueError(f"DynamicsConfig.polynomial_order: expected 2 <= order < window_frames "
                             f"({self.window_frames}), got {self.polynomial_order}")
        if not self.friction_mu > 0.0:
            raise ValueError(f"DynamicsConfig.friction_mu: expected > 0, got {self.friction_mu}")

    def cutoff_hz(self, fps: float = 30.0) -> float:
        """-3 dB frequency (Hz) of the smoothing in front of the differences at ``fps``."""
        return cutoff_hz(self.window_frames, self.polynomial_order, fps)

    def to_dict(self) -> dict:
        """The configuration as recorded in manifests and result files (with the motor table's source)."""
        return {**asdict(self), "smoothing": "savitzky-golay on the configuration manifold",
                "cutoff_hz_at_30fps": round(self.cutoff_hz(), 3), "motor_table": MOTOR_SOURCE}


@dataclass(frozen=True)
class PhysicalSeries:
    """Per-frame physical quantities of one ``T``-frame clip (module docstring).

    Attributes:
        com_margin_m: ``(T,)`` signed margin of the CoM ground projection to the support polygon (m, +
            inside); ``-inf`` where no foot is in contact.
        zmp_margin_m: ``(T,)`` the same for the ZMP; ``-inf`` with no support or where ``F_z <= 0``.
        pulling: ``(T,)`` bool, the motion needs ``F_z <= 0`` (a pulling floor).
        torque_ratio: ``(T, 29)`` ``|tau_j| / tau_max_j`` (official joint order); NaN where not computed
            (``torques=False``) or for a joint missing from the motor table.
        velocity_ratio: ``(T, 29)`` ``|v_j| / v_max_j``.
        contact: ``(T, 2)`` bool, left / right foot in contact.
        com_xy: ``(T, 2)`` CoM ground projection (m).
        zmp_xy: ``(T, 2)`` ZMP (m); NaN where ``F_z <= 0``.
        residual_n: ``(T,)`` norm of the part of the required force no feasible foot wrench provides (N);
            NaN where torques were not computed.
        missing_joints: joints without a motor in the table (their ratio columns are NaN).
    """

    com_margin_m: np.ndarray
    zmp_margin_m: np.ndarray
    pulling: np.ndarray
    torque_ratio: np.ndarray
    velocity_ratio: np.ndarray
    contact: np.ndarray
    com_xy: np.ndarray
    zmp_xy: np.ndarray
    residual_n: np.ndarray
    missing_joints: tuple[str, ...] = ()

    @property
    def num_frames(self) -> int:
        return self.com_margin_m.shape[0]


@functools.cache
def sole_frame(robot: G1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per foot: sole-rectangle centre ``(2, 3)`` and half extents ``(2, 2)`` (foot frame), corners ``(2, 4, 3)``."""
    low, high = robot.sole_points.min(axis=1), robot.sole_points.max(axis=1)            # (2, 3)
    plane = robot.sole_points[..., 2].mean(axis=1)
    centres = np.column_stack([(low[:, :2] + high[:, :2]) / 2, plane])
    halves = (high[:, :2] - low[:, :2]) / 2
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64)
    corners = np.concatenate([centres[:, None, :2] + signs[None] * halves[:, None],
                              np.broadcast_to(plane[:, None, None], (2, 4, 1))], axis=2)
    for array in (centres, halves, corners):
        array.flags.writeable = False  # cached per robot: shared by every call
    return centres, halves, corners


def sole_rectangle_excess_m(robot: G1) -> float:
    """Largest distance (m) from a sole-rectangle corner to the hull of the sole points (both feet)."""
    _, _, corners = sole_frame(robot)
    excess = []
    for f in range(2):
        points = robot.sole_points[f, :, :2]
        hull = points[hull_vertices(points)]
        active = np.ones((4, hull.shape[0]), dtype=bool)
        margin = support_margin(np.broadcast_to(hull, (4, *hull.shape)), active, corners[f, :, :2])
        excess.append(float(-margin.min()))
    return max(excess)


def support_corners(robot: G1, poses: BodyPoses) -> np.ndarray:
    """``(T, 8, 2)`` ground projections (m, world) of the sole rectangles' corners, left foot's 0-3 then right's
    4-7, in order round each sole: the support outline of the balance filter and the retargeter's balance."""
    _, _, corners = sole_frame(robot)
    world = poses.positions[:, robot.foot_bodies, None] + np.einsum(
        "tfij,fkj->tfki", poses.rotations[:, robot.foot_bodies], corners)
    return world[..., :2].reshape(len(world), 8, 2)


#: Candidate hull edges of the two feet's sole parallelograms (corners 0-3 left, 4-7 right, in order round
#: each sole): two adjacent sides per sole (the other two are parallel to them) and every pair across.
SOLE_PAIRS = np.array([(0, 1), (1, 2), (4, 5), (5, 6)] + [(i, j) for i in range(4) for j in range(4, 8)])
SOLE_PAIRS.flags.writeable = False

_WORK = threading.local()


def _work_data(dyn: DynamicsModel) -> pin.Data:
    """This thread's pinocchio work buffer for ``dyn`` (``createData`` costs about as much as 100 rnea calls)."""
    buffers = _WORK.__dict__.setdefault("buffers", {})
    if dyn not in buffers:
        buffers[dyn] = dyn.data()
    return buffers[dyn]


def physical_series(motion: RobotMotion, config: DynamicsConfig = DynamicsConfig(), robot: G1 | None = None,
                    torques: bool = True, poses: BodyPoses | None = None) -> PhysicalSeries:
    """The per-frame physical series of ``motion`` (module docstring); ``torques=False`` skips the QP
    and the torques (balance only).  ``poses``: the forward kinematics of ``motion`` with sole points
    when the caller has it already (e.g. ``ClipKinematics.poses``); computed here otherwise.

    Raises:
        RobotAssetError: the robot asset is not usable for the dynamics (see
            :func:`beat2g1.dynamics.model.dynamics_model`).
        ValueError: ``poses`` do not belong to ``motion`` and ``robot`` (frames, asset or sole points).
    """
    robot = robot or load_g1()
    dyn = dynamics_model(robot)
    model, data = dyn.model, _work_data(dyn)
    frames = motion.num_frames
    if poses is None:
        poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot, sole_points=True)
    elif (poses.positions.shape[:2] != (frames, robot.num_bodies) or poses.sole_points is None
          or poses.asset_sha256 != robot.asset.sha256):
        raise ValueError(
            f"poses: expected fk(...) of this {frames}-frame motion with sole_points=True and robot asset "
            f"{robot.asset.sha256[:12]}, got positions {poses.positions.shape} of asset {poses.asset_sha256[:12]} "
            f"{'without' if poses.sole_points is None else 'with'} sole points; pass the clip's own poses or None"
        )
    soles = poses.sole_points                                                    # (T, 2, K, 3)
    contact = contact_mask(soles, motion.fps, config.contact)                    # (T, 2)

    v, a = tangent_derivatives(motion.root_pos, motion.root_quat_wxyz, motion.q, motion.fps,
                               config.window_frames, config.polynomial_order)
    qpin = dyn.qpos(motion.root_pos, motion.root_quat_wxyz, motion.q)
    tau = np.empty((frames, model.nv))
    for t in range(frames):
        tau[t] = pin.rnea(model, data, qpin[t], v[t], a[t])

    base_rotation = quat_wxyz_to_matrix(motion.root_quat_wxyz)
    force = np.einsum("tij,tj->ti", base_rotation, tau[:, :3])
    moment = np.einsum("tij,tj->ti", base_rotation, tau[:, 3:6]) + np.cross(motion.root_pos, force)
    required = np.concatenate([force, moment], axis=1)                           # (T, 6) world, about origin
    pulling = ~(force[:, 2] > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        zmp = np.stack([-moment[:, 1] / force[:, 2], moment[:, 0] / force[:, 2]], axis=1)
    zmp[pulling] = np.nan

    com = centre_of_mass(robot, poses)
    centres, halves, _ = sole_frame(robot)
    foot_rotation = poses.rotations[:, robot.foot_bodies]                         # (T, 2, 3, 3)
    foot_position = poses.positions[:, robot.foot_bodies]                         # (T, 2, 3)
    support_xy = support_corners(robot, poses)
    active = np.repeat(contact, 4, axis=1)
    queries = np.stack([com[:, :2], np.nan_to_num(zmp, nan=0.0)], axis=1)              # (T, 2, 2)
    margins = support_margins(support_xy, active, queries, SOLE_PAIRS)
    com_margin, zmp_margin = margins[:, 0], margins[:, 1]
    zmp_margin[pulling] = -np.inf

    limits = motor_limits(robot.joint_names)
    velocity_ratio = np.abs(v[:, 6:]) / limits.velocity_rad_s
    torque_ratio = np.full((frames, len(robot.joint_names)), np.nan)
    residual = np.full(frames, np.nan)
    if torques:
        centre_world = foot_position + np.einsum("tfij,fj->tfi", foot_rotation, centres)
        maps = wrench_maps(foot_rotation, centre_world)
        constraints = np.stack([foot_constraints(*halves[f], config.friction_mu) for f in range(2)])
        foot_wrench, res = split_wrenches(required, maps, contact, constraints)
        residual = np.linalg.norm(res[:, :3], axis=1)
        world = np.einsum("tfij,tfj->tfi", maps, np.nan_to_num(foot_wrench))      # world, about origin
        joint_tau = tau[:, 6:] - contact_joint_torques(robot, poses.rotations, poses.positions, world)
        joint_tau[~np.isfinite(foot_wrench).all(axis=(1, 2))] = np.nan
        torque_ratio = np.abs(joint_tau) / limits.effort_n_m
    return PhysicalSeries(com_margin_m=com_margin, zmp_margin_m=zmp_margin, pulling=pulling,
                          torque_ratio=torque_ratio, velocity_ratio=velocity_ratio, contact=contact,
                          com_xy=com[:, :2], zmp_xy=zmp, residual_n=residual, missing_joints=limits.missing)
