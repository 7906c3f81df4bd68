"""Retargeting on closed-form human poses with known robot answers, limits, convergence and determinism."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.beat2 import Beat2Motion
from beat2g1.retarget import Retargeter, gmr_config, preset
from beat2g1.retarget.model import ik_model
from beat2g1.robot import fk
from beat2g1.smplx import JOINT_NAMES, standing_trans

J = {name: k for k, name in enumerate(JOINT_NAMES)}


def human(rotations: dict[str, tuple[str, float]], frames: int = 12) -> Beat2Motion:
    """A static SMPL-X pose: ``{joint: (axis, angle)}`` local rotations (rad) in the rest frame, Y up."""
    poses = np.zeros((frames, 55, 3))
    for name, (axis, angle) in rotations.items():
        poses[:, J[name]] = Rotation.from_euler(axis, angle).as_rotvec()
    return Beat2Motion(poses=poses.reshape(frames, 165).astype(np.float32),
                       trans=np.tile(standing_trans(), (frames, 1)), betas=np.zeros(300, np.float32),
                       expressions=np.zeros((frames, 100)), mocap_frame_rate=30, model="smplx2020", gender="neutral")


ARMS_DOWN = {"left_shoulder": ("z", -np.pi / 2), "right_shoulder": ("z", np.pi / 2)}
#: Arms 20 degrees out from the sides: the hands clear the G1's wider hips.
ARMS_LOW = {"left_shoulder": ("z", -np.pi / 2 + 0.35), "right_shoulder": ("z", np.pi / 2 - 0.35)}


def joint(result, robot, name):
    return result.motion.q[:, robot.joint_index(name)]


def test_arms_down_gives_neutral_shoulders_and_straight_elbows(retargeter):
    robot = retargeter.robot
    result = retargeter(human(ARMS_DOWN))
    # Hands straight down would sit in the hip shells' hulls: the clearance margin turns the arms a little (the arms
    # give way, not the pelvis: it stays on its target).
    clearance = result.report.min_clearance_m       # None: no protected pair came within its margin
    spec = retargeter.config.clearance
    assert clearance is None or clearance >= spec.margin_m - spec.tolerance_m
    assert result.report.position_error["pelvis"][2] < 0.005
    for side in ("left", "right"):
        assert np.all(np.abs(joint(result, robot, f"{side}_shoulder_pitch_joint")) < 0.35)
        assert np.all(np.abs(joint(result, robot, f"{side}_shoulder_roll_joint")) < 0.2)
        assert np.all(np.abs(joint(result, robot, f"{side}_shoulder_yaw_joint")) < 0.45)
        # G1 elbow q = 0 is a 90 degree bend with the forearm forward; about +pi/2 straightens the arm (its link
        # offsets make the straight arm ~9 degrees short of pi/2).
        assert np.all(np.abs(joint(result, robot, f"{side}_elbow_joint") - np.pi / 2) < 0.2)
    np.testing.assert_allclose(joint(result, robot, "left_shoulder_roll_joint"),
                               -joint(result, robot, "right_shoulder_roll_joint"), atol=0.02)


def test_arm_raised_sideways_rolls_the_shoulder_mirrored(retargeter):
    robot = retargeter.robot
    result = retargeter(human({"left_shoulder": ("z", 0.0)} | {"right_shoulder": ("z", 0.0)}))  # T-pose arms
    left, right = joint(result, robot, "left_shoulder_roll_joint"), joint(result, robot, "right_shoulder_roll_joint")
    assert np.all((left > 1.2) & (left < 1.75))
    np.testing.assert_allclose(left, -right, atol=0.02)
    poses = fk(result.motion.root_pos, result.motion.root_quat_wxyz, result.motion.q, robot)
    for side in ("left", "right"):  # the upper arm is horizontal, as the subject's
        rise = poses.position(f"{side}_elbow_link")[:, 2] - poses.position(f"{side}_shoulder_roll_link")[:, 2]
        assert np.all(np.abs(rise) < 0.03)


def test_squat_bends_both_knees(retargeter):
    robot = retargeter.robot
    squat = human(ARMS_DOWN | {"left_hip": ("x", -1.2), "right_hip": ("x", -1.2), "left_knee": ("x", 1.9),
                               "right_knee": ("x", 1.9), "left_ankle": ("x", -0.7), "right_ankle": ("x", -0.7)})
    result = retargeter(squat)
    left, right = joint(result, robot, "left_knee_joint"), joint(result, robot, "right_knee_joint")
    assert np.all(left > 1.0) and np.all(right > 1.0)
    np.testing.assert_allclose(left, right, atol=0.05)
    assert result.report.penetration_frames == 0


def test_limits_hold_and_output_is_grounded_and_deterministic(retargeter):
    robot = retargeter.robot
    rng = np.random.default_rng(4)
    frames = 60
    motion = human(ARMS_DOWN, frames)
    poses = motion.poses.reshape(frames, 55, 3).astype(np.float64)
    for name in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "spine2", "left_hip"):
        poses[:, J[name]] += np.cumsum(rng.normal(0, 0.08, (frames, 3)), axis=0)  # wild random walk
    wild = dataclasses.replace(motion, poses=poses.reshape(frames, 165).astype(np.float32))
    a, b = retargeter(wild), retargeter(wild)
    np.testing.assert_array_equal(a.motion.qpos, b.motion.qpos)
    assert np.all(a.motion.q >= robot.joint_lower - 1e-9) and np.all(a.motion.q <= robot.joint_upper + 1e-9)
    feet = fk(a.motion.root_pos, a.motion.root_quat_wxyz, a.motion.q, robot).sole_points[..., 2].min(axis=2)
    planted = a.contacts.planted
    assert a.canonicalization.ground_method == "planted frames"
    assert np.median(feet[planted]) == pytest.approx(0.0, abs=1e-9)  # grounded on the planted frames
    assert a.motion.root_pos[0, :2] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_static_pose_takes_one_step_a_frame_after_the_first(retargeter):
    report = retargeter(human(ARMS_LOW, frames=20)).report
    assert report.iterations_max > 1                        # frame 0 starts from the standing pose
    assert report.iterations_mean * 20 <= report.iterations_max + 19
    assert report.refinement["fallback_windows"] == [] or report.refinement["fallback_windows"] == ()


def test_unreachable_target_finishes_and_is_recorded(retargeter, monkeypatch):
    import beat2g1.retarget.clip as clip

    original = clip.segment_targets
    wrist = next(k for k, t in enumerate(retargeter.config.tasks) if t.body == "left_wrist_yaw_link")

    def far(*args, **kwargs):
        targets = original(*args, **kwargs)
        positions = targets.positions.copy()
        positions[:, wrist] += [2.0, 0.0, 0.0]  # 2 m in front of the robot
        return dataclasses.replace(targets, positions=positions)

    monkeypatch.setattr(clip, "segment_targets", far)
    report = retargeter(human(ARMS_LOW)).report
    assert report.unreached_frames == report.frames and report.failed_frames == 0
    assert report.position_error["left_wrist_yaw_link"][0] > 1.0
    assert report.position_error["right_wrist_yaw_link"][0] < 0.01   # the rest of the body is not dragged along


def test_non_finite_targets_are_a_clip_error_naming_the_phase(retargeter, monkeypatch):
    import beat2g1.retarget.clip as clip
    from beat2g1.errors import NonFiniteError

    original = clip.segment_targets

    def broken(*args, **kwargs):
        targets = original(*args, **kwargs)
        positions = targets.positions.copy()
        positions[3, 0, 0] = np.nan
        return dataclasses.replace(targets, positions=positions)

    monkeypatch.setattr(clip, "segment_targets", broken)
    with pytest.raises(NonFiniteError, match=r"targets on 1 frames \(first \[3\]\)"):
        retargeter(human(ARMS_DOWN))


def test_report_fields(retargeter):
    report = retargeter(human(ARMS_LOW)).report
    assert set(report.position_error) == {t.body for t in retargeter.config.tasks if t.position_cost > 0}
    assert all(p95 <= top + 1e-12 for _, p95, top in report.position_error.values())
    assert report.penetration_frames == 0 and report.capped_frames == 0 and report.failed_frames == 0
    assert report.target_error_p95_reached_m is not None and report.refinement["iterations"] >= 1
    assert set(report.contacts["phase_frames"]) == {"stance", "lift", "travel", "land"}
    assert report.preset == "default" and report.frames == 12


def test_gmr_preset_reproduces_gmr_setup(body):
    config = gmr_config()
    assert {t.stage for t in config.tasks} == {1, 2} and config.damping == 0.5 and config.dt == 0.002
    assert not config.velocity_limit and config.clearance is None and config.error_decrease == 1e-3
    assert config.solve == "mink" and config.refine is None
    retargeter = Retargeter(body, config)
    model = ik_model(retargeter.robot, config)
    assert model.site("left_toe_link") is not None
    assert tuple(model.joint("left_hip_pitch_joint").range) == (-1.57, 1.57)
    result = retargeter(human(ARMS_DOWN))
    assert result.report.preset == "gmr" and result.motion.num_frames == 12
    with pytest.raises(ValueError, match="unknown retarget preset"):
        preset("gmr2")
