"""Retargeting configurations: the toolkit's default and a reproduction of GMR's published setup.

Every number that changes a retargeted clip lives in :class:`RetargetConfig` (versioned, recorded
in each clip's report and in the dataset manifest).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from beat2g1.errors import ConfigurationError
from beat2g1.retarget.balance import BalanceSpec
from beat2g1.retarget.hands import HandLegSpec
from beat2g1.retarget.plan import PlanSpec
from beat2g1.retarget.refine import RefineSpec

RETARGET_CONFIG_VERSION = 4

#: Joint velocity limits (rad/s) of the Unitree G1 URDF, by joint-name fragment (g1.md, "Effort and velocity").
G1_VELOCITY_LIMITS: tuple[tuple[str, float], ...] = (
    ("hip_pitch", 32.0), ("hip_yaw", 32.0), ("waist_yaw", 32.0), ("hip_roll", 20.0), ("knee", 20.0),
    ("shoulder", 37.0), ("elbow", 37.0), ("wrist_roll", 37.0), ("ankle", 30.0), ("waist_roll", 30.0),
    ("waist_pitch", 30.0), ("wrist_pitch", 22.0), ("wrist_yaw", 22.0),
)


@dataclass(frozen=True)
class TaskSpec:
    """One frame task: robot ``body`` (or site) tracks a target built from SMPL-X ``joint``.

    ``position_cost`` / ``orientation_cost`` weight the metre and radian errors (mink ``FrameTask``).
    ``stage`` selects the solver stage (GMR uses two; the default uses one).  For the GMR preset,
    ``scale`` is GMR's per-body scale factor, ``rotation_offset`` its wxyz offset (right-multiplied)
    and ``position_offset`` its offset in the offset-rotated frame.
    """

    body: str
    joint: str
    position_cost: float
    orientation_cost: float
    stage: int = 1
    frame_type: str = "body"
    scale: float = 1.0
    rotation_offset: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    position_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ClearanceSpec:
    """Limbs kept apart on the collision model's hulls (the self-collision filter's geometry,
    :mod:`beat2g1.retarget.clearance`): protected pairs at least ``margin_m`` apart (signed hull distance), watched
    as constraint rows once their bounding spheres come within ``margin_m + activation_m``."""

    # 1 cm: the linearised rows of one 30 fps frame move a hand by up to ~1 cm (measured), so 1 cm of margin keeps
    # the hulls apart between solves; the filter's own threshold (2 cm of depth) is never approached.
    margin_m: float = 0.01
    activation_m: float = 0.005
    tolerance_m: float = 0.002   # a frame is re-solved when a pair comes this far inside its margin


@dataclass(frozen=True)
class ContactSpec:
    """How the subject's foot contacts are found and how the robot keeps them (:mod:`beat2g1.retarget.contacts`,
    :mod:`beat2g1.retarget.feet`).

    Detection (subject side, SMPL-X heel = ankle joint and toe = foot joint, heights above the estimated
    floor minus the point's rest height, 3-D speeds by central differences):

    * a point *enters* contact at ``enter_height_m`` / ``enter_speed_m_s`` and *stays* in it while within
      ``hold_height_m`` / ``hold_speed_m_s`` (hysteresis: a run of "hold" frames containing an "enter"
      frame); runs shorter than ``min_frames`` are dropped.  Measured on real motion (contacts.md): planted
      feet move at a median 2 cm/s, swinging ones at 0.3-0.8 m/s; mocap noise of 1-3 mm adds ~6 cm/s.
    * the floor is the median, over frames whose lowest point is slower than ``enter_speed_m_s``, of the
      per-frame lowest point's height minus its rest height: robust to a crouch (the feet stay down), an
      outlier frame and a floor not at 0.  Fewer than ``min_floor_frames`` such frames (a jump, a fall):
      the ``fallback_quantile`` of all frames, recorded in the clip's report.

    Robot side:

    * ``knee_min_flexion_rad``: the knee targets never straighten beyond this smooth floor (softness
      ``knee_softness_rad``).  The G1's knee stop is -0.087 rad; at a straight knee the foot-height
      Jacobian vanishes and 1 mm of pelvis height moves the knee by ~0.1 rad, so warm-started IK chatters
      on the stop.  A floor *in target space* keeps the solver away from the singularity; a narrowed joint
      range would be a hard stop again.  ``reach_margin_m`` shortens the robot's reach in the targets, for
      the millimetres its leg model leaves out (hip yaw, ankle offsets); and the posture task pulls each
      knee towards the subject's floored flexion (``knee_posture_cost``, per rad), so a swing foot whose
      target lies a few millimetres beyond reach leaves its knee bent rather than on the stop.
    * the feet's stances, steps and taps are planned in :mod:`beat2g1.retarget.plan` (:class:`PlanSpec`, the
      configuration's ``feet``) and held exactly by the solve.
    * the pelvis height on planted frames is the height at which the robot's own leg, bent like the
      subject's, puts the planted sole on the floor (a smooth minimum over the planted feet, softness
      ``pelvis_softness_m``, then min-filtered and smoothed over ``pelvis_smoothing_frames``); elsewhere the
      subject's scaled height plus the interpolated difference; a foot in the air whose target lies beyond the
      leg lowers it too, by ``swing_pelvis_drop_m`` at most (a foot further out is left to the IK).
    * grounding (canonicalisation) uses the robot's sole heights on the subject's planted frames.
    """

    enter_height_m: float = 0.03
    enter_speed_m_s: float = 0.15
    hold_height_m: float = 0.05
    hold_speed_m_s: float = 0.50
    min_frames: int = 3
    min_floor_frames: int = 5
    fallback_quantile: float = 0.05
    knee_min_flexion_rad: float = 0.12
    knee_softness_rad: float = 0.03
    reach_margin_m: float = 0.002
    knee_posture_cost: float = 0.6      # 0.3: a real clip's knee on its stop 17 %; 1.0: kick torque > 1
    pelvis_softness_m: float = 0.005
    lock_position_cost: float = 100.0       # a held foot whose rows the per-frame QP cannot satisfy becomes a task
    lock_orientation_cost: float = 30.0     # ... with these costs (counted as lock_fallback_frames)
    pelvis_smoothing_frames: float = 2.0
    swing_pelvis_drop_m: float = 0.03
    robot_contact_height_m: float = 0.02   # report: the robot's foot is planted within this height ...
    robot_contact_speed_m_s: float = 0.15  # ... and below this horizontal sole speed


@dataclass(frozen=True)
class RetargetConfig:
    """How SMPL-X joints become G1 configurations.

    Attributes:
        name: ``"default"`` (this toolkit's method) or ``"gmr"`` (GMR's published configuration).
        targets: ``"segments"`` scales the subject's own segment lengths to the robot's;
            ``"gmr"`` applies GMR's height guess ``h = 1.66 + 0.1 beta_0`` and per-body scales.
        tasks: the frame tasks.
        posture_cost: weak pull towards the standing pose (per joint-name fragment, else ``posture_default``).
        damping: damping of the IK QP (mink ``solve_ik(damping=...)``).
        task_lm_damping: Levenberg-Marquardt term of each frame task, which softens unreachable targets.
        dt: IK time step in seconds; with the velocity limit active it bounds each solve's step to
            ``velocity * dt`` (the default uses one frame, 1/30 s).
        max_iterations: solves per frame before giving up (the frame is then counted as capped).
        first_frame_iterations: solves allowed for frame 0, which starts from the standing pose.
        position_tolerance: a frame has converged when every position-tracked frame is within this
            distance of its target (m) ...
        step_tolerance: ... or when a solve changes no joint by more than this (rad): the target is
            as close as the limits allow.
        error_decrease: GMR's rule instead: stop when the stage error drops by less than this.
        velocity_limit: pass mink's ``VelocityLimit`` (by keyword; GMR's call silently drops it).
        clearance: limbs kept apart on the self-collision filter's hulls (:class:`ClearanceSpec`), or None.
        contacts: contact-aware legs and grounding (:class:`ContactSpec`), or None (GMR: none).
        feet: the feet's plan (:class:`~beat2g1.retarget.plan.PlanSpec`).
        refine: the whole-clip refinement (:class:`~beat2g1.retarget.refine.RefineSpec`), or None (GMR: none).
        balance: the centre-of-mass path the refinement tracks, its ZMP inside the feet
            (:class:`~beat2g1.retarget.balance.BalanceSpec`; needs ``refine``), or None (GMR: none).
        hand_legs: arm targets abducted to keep the hands outside the legs (:class:`~beat2g1.retarget.hands.
            HandLegSpec`; the ``segments`` targets only), or None (GMR: none).
        solve: ``"lean"`` (the default's per-frame pass, :mod:`beat2g1.retarget.framepass`, then the refinement)
            or ``"mink"`` (GMR's: stock ``mink.solve_ik`` stages, :mod:`beat2g1.retarget.solver`).
        smoothing_cutoff_hz: zero-phase low-pass on the joint trajectories after IK (0: off, the
            default: the warm-started, damped IK adds no jitter of its own, a filter would hide the input's
            jitter from the high-frequency filter, and at 8 Hz it pushed hands ~2 mm into the torso).
    """

    version: int = RETARGET_CONFIG_VERSION
    name: str = "default"
    targets: str = "segments"
    tasks: tuple[TaskSpec, ...] = ()
    posture_default: float = 0.02
    posture_cost: tuple[tuple[str, float], ...] = ()
    damping: float = 1e-3
    task_lm_damping: float = 1e-2
    solver: str = "daqp"
    dt: float = 1.0 / 30.0
    max_iterations: int = 8
    first_frame_iterations: int = 60
    position_tolerance: float = 5e-3
    step_tolerance: float = 2e-3
    error_decrease: float | None = None
    velocity_limit: bool = True
    velocity_limits: tuple[tuple[str, float], ...] = G1_VELOCITY_LIMITS
    clearance: ClearanceSpec | None = field(default_factory=ClearanceSpec)
    contacts: ContactSpec | None = field(default_factory=ContactSpec)
    feet: PlanSpec = field(default_factory=PlanSpec)
    refine: RefineSpec | None = field(default_factory=RefineSpec)
    balance: BalanceSpec | None = field(default_factory=BalanceSpec)
    hand_legs: HandLegSpec | None = field(default_factory=HandLegSpec)
    solve: str = "lean"
    smoothing_cutoff_hz: float = 0.0
    joint_ranges: tuple[tuple[str, float, float], ...] = ()  # narrowed ranges (GMR's XML); empty: the model's


def default_config() -> RetargetConfig:
    """The toolkit's retargeter: segment-length scaling, planned feet held exactly, a lean per-frame pass and a
    whole-clip refinement, clearance on the filter's hulls, joint and speed limits.

    No knee tasks: with the hip fixed by the pelvis pose and the ankle's position and orientation
    tracked, each leg's six joints are already determined (a knee target would only add conflicts).
    """
    # The pelvis outweighs the arms: a hand kept off the thigh (clearance) is not bought by moving the whole body.
    tasks = (
        TaskSpec("pelvis", "pelvis", 30.0, 5.0),
        TaskSpec("torso_link", "spine3", 0.0, 4.0),
        *(TaskSpec(f"{s}_ankle_roll_link", f"{s}_ankle", 10.0, 3.0) for s in ("left", "right")),
        *(TaskSpec(f"{s}_elbow_link", f"{s}_elbow", 3.0, 0.0) for s in ("left", "right")),
        *(TaskSpec(f"{s}_wrist_yaw_link", f"{s}_wrist", 6.0, 0.5) for s in ("left", "right")),
    )
    # Waist joints are held harder (waist twist is a known GMR artefact).
    posture = (("waist", 0.5),)
    return RetargetConfig(tasks=tasks, posture_cost=posture, damping=0.05, max_iterations=4, step_tolerance=0.02)


def gmr_config() -> RetargetConfig:
    """GMR's SMPL-X -> G1 setup (``ik_configs/smplx_to_g1.json``, retargeting.md §1): two stages,
    ``lm_damping`` 1, damping 0.5, dt = 0.002, up to 11 solves per stage while the error drops by
    more than 1e-3, ConfigurationLimit only, no posture/collision handling, narrowed joint ranges."""
    pelvis_off = (0.5, -0.5, -0.5, -0.5)
    hip_off = (0.4268, -0.5638, -0.5638, -0.4268)
    tasks = []
    for stage, weights in ((1, {"pelvis": (100, 10), "hip": (0, 10), "knee": (0, 10), "toe": (100, 10),
                                "torso": (0, 10), "arm": (0, 10)}),
                           (2, {"pelvis": (100, 5), "hip": (10, 5), "knee": (10, 5), "toe": (100, 50),
                                "torso": (0, 10), "arm": (10, 5)})):
        tasks.append(TaskSpec("pelvis", "pelvis", *weights["pelvis"], stage, scale=0.9, rotation_offset=pelvis_off))
        tasks.append(TaskSpec("torso_link", "spine3", *weights["torso"], stage, scale=0.9, rotation_offset=pelvis_off))
        for side, sign in (("left", 1.0), ("right", -1.0)):
            tasks += [
                TaskSpec(f"{side}_hip_roll_link", f"{side}_hip", *weights["hip"], stage, scale=0.9,
                         rotation_offset=hip_off),
                TaskSpec(f"{side}_knee_link", f"{side}_knee", *weights["knee"], stage, scale=0.9,
                         rotation_offset=pelvis_off),
                TaskSpec(f"{side}_toe_link", f"{side}_foot", *weights["toe"], stage, frame_type="site", scale=0.9,
                         rotation_offset=pelvis_off, position_offset=(0.0, 0.02 * sign, 0.0)),
                TaskSpec(f"{side}_shoulder_yaw_link", f"{side}_shoulder", *weights["arm"], stage, scale=0.8,
                         rotation_offset=(0.7071, 0.0, -0.7071, 0.0) if side == "left"
                         else (0.0, 0.7071, 0.0, 0.7071)),
                TaskSpec(f"{side}_elbow_link", f"{side}_elbow", *weights["arm"], stage, scale=0.8,
                         rotation_offset=(1.0, 0.0, 0.0, 0.0) if side == "left" else (0.0, 0.0, 0.0, -1.0)),
                TaskSpec(f"{side}_wrist_yaw_link", f"{side}_wrist", *weights["arm"], stage, scale=0.8,
                         rotation_offset=(1.0, 0.0, 0.0, 0.0) if side == "left" else (0.0, 0.0, 0.0, -1.0)),
            ]
    def mirrored(side: str, low: float, high: float) -> tuple[float, float]:
        return (low, high) if side == "left" else (-high, -low)

    ranges = []
    for side in ("left", "right"):
        ranges += [
            (f"{side}_hip_pitch_joint", -1.57, 1.57), (f"{side}_hip_roll_joint", *mirrored(side, -0.52, 1.57)),
            (f"{side}_hip_yaw_joint", -1.57, 1.57), (f"{side}_shoulder_pitch_joint", -3.09, 1.149),
            (f"{side}_shoulder_roll_joint", *mirrored(side, -0.6, 2.25)),
            (f"{side}_shoulder_yaw_joint", *mirrored(side, -1.4, 2.0)), (f"{side}_elbow_joint", -1.05, 1.7),
        ]
    ranges.append(("waist_yaw_joint", -1.57, 1.57))
    return RetargetConfig(
        name="gmr", targets="gmr", tasks=tuple(tasks), posture_default=0.0, damping=0.5, task_lm_damping=1.0,
        dt=0.002, max_iterations=11, first_frame_iterations=11, position_tolerance=0.0, step_tolerance=0.0,
        error_decrease=1e-3, velocity_limit=False, clearance=None, contacts=None, refine=None, balance=None,
        hand_legs=None,
        solve="mink", smoothing_cutoff_hz=0.0, joint_ranges=tuple(ranges),
    )


PRESETS = {"default": default_config, "gmr": gmr_config}


def preset(name: str) -> RetargetConfig:
    """A named configuration; a :class:`~beat2g1.errors.ConfigurationError` lists the known names."""
    if name not in PRESETS:
        raise ConfigurationError(f"unknown retarget preset {name!r}; choose one of {', '.join(PRESETS)}")
    return PRESETS[name]()
