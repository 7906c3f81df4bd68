"""beat2g1.dynamics against independent references: MuJoCo's inverse dynamics, pinocchio's CoM, closed forms."""

import copy
import dataclasses

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from beat2g1.dynamics import DynamicsConfig, dynamics_model, motor_limits, physical_series
from beat2g1.dynamics.derivatives import tangent_derivatives
from beat2g1.dynamics.support import support_margin
from beat2g1.motion import RobotMotion
from beat2g1.robot import RobotAssetError
from tests.conftest import random_motion


def standing(robot, frames=60):
    return RobotMotion.from_qpos(np.tile(robot.standing_qpos, (frames, 1)))


def test_inverse_dynamics_matches_mujoco(robot):
    """rnea on the series' (q, v, a) equals mj_inverse on the same state to 1e-6 N*m (no contacts)."""
    root, quat, q = random_motion(robot, 40, seed=3)
    rng = np.random.default_rng(0)
    dyn = dynamics_model(robot)
    model = copy.deepcopy(robot.model)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT  # no contacts, no limits: rigid-body only
    data, mj = dyn.data(), mujoco.MjData(model)
    for t in range(40):
        v, a = rng.normal(size=35), rng.normal(size=35) * 10
        mj.qpos[:] = np.concatenate([root[t], quat[t], q[t]])
        # MuJoCo's free joint: world linear velocity, body angular velocity; pinocchio: both in the base frame.
        rotation = mj.qpos[3:7]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, rotation)
        R = R.reshape(3, 3)
        mj.qvel[:] = np.concatenate([R @ v[:3], v[3:]])
        mj.qacc[:] = np.concatenate([R @ (a[:3] + np.cross(v[3:6], v[:3])), a[3:]])
        mujoco.mj_inverse(model, mj)
        tau = pin.rnea(dyn.model, data, dyn.qpos(root[t:t + 1], quat[t:t + 1], q[t:t + 1])[0], v, a)
        np.testing.assert_allclose(tau[6:], mj.qfrc_inverse[6:], rtol=0, atol=1e-6)
        np.testing.assert_allclose(R @ tau[:3], mj.qfrc_inverse[:3], rtol=0, atol=1e-6)
        np.testing.assert_allclose(tau[3:6], mj.qfrc_inverse[3:6], rtol=0, atol=1e-6)


def test_model_mass_and_com(robot):
    dyn = dynamics_model(robot)
    assert dyn.total_mass_kg == pytest.approx(33.341142, abs=1e-6)
    motion = RobotMotion(*random_motion(robot, 20, seed=5))
    series = physical_series(motion, robot=robot, torques=False)
    data = dyn.data()
    for t, qpin in enumerate(dyn.qpos(motion.root_pos, motion.root_quat_wxyz, motion.q)):
        np.testing.assert_allclose(series.com_xy[t], pin.centerOfMass(dyn.model, data, qpin)[:2], atol=1e-12)


def test_derivatives_exact_for_cubics(robot):
    """Cubic joint trajectories and a constant-rate turn: exact velocities/accelerations, edges included."""
    t = np.arange(30) / 30.0
    q = np.outer(0.5 * t**3 - t**2 + 0.3 * t, np.ones(29))
    angle = 0.8 * t
    quat = np.column_stack([np.cos(angle / 2), np.zeros(30), np.zeros(30), np.sin(angle / 2)])
    root = np.column_stack([t, np.zeros(30), np.full(30, 0.7)])
    v, a = tangent_derivatives(root, quat, q, 30.0, 7, 3)
    np.testing.assert_allclose(v[:, 6:], np.outer(1.5 * t**2 - 2 * t + 0.3, np.ones(29)), atol=1e-9)
    np.testing.assert_allclose(a[:, 6:], np.outer(3 * t - 2, np.ones(29)), atol=1e-8)
    np.testing.assert_allclose(v[:, 5], 0.8, atol=1e-9)                      # yaw rate, body frame
    np.testing.assert_allclose(v[:, 0], np.cos(angle), atol=1e-6)             # world x velocity in the base frame
    # Straight line at 1 m/s: p'' = 0, so the local linear acceleration d/dt (R^T p') is -w x v_local.
    expected = -np.cross([0.0, 0.0, 0.8], np.column_stack([np.cos(angle), -np.sin(angle), np.zeros(30)]))
    np.testing.assert_allclose(a[:, :3], expected, atol=1e-5)


def test_support_margin_closed_form():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)[None].repeat(4, axis=0)
    x = np.array([[0.5, 0.5], [0.5, 0.1], [2.0, 0.5], [2.0, 2.0]])
    margin = support_margin(square, np.ones((4, 4), dtype=bool), x)
    np.testing.assert_allclose(margin, [0.5, 0.1, -1.0, -np.sqrt(2)], atol=1e-12)
    none = support_margin(square[:1], np.zeros((1, 4), dtype=bool), x[:1])
    assert none[0] == -np.inf


def test_standing_is_balanced_and_static(robot):
    series = physical_series(standing(robot), robot=robot)
    assert series.contact.all() and not series.pulling.any()
    np.testing.assert_allclose(series.zmp_xy, series.com_xy, atol=1e-9)  # static: ZMP = CoM projection
    assert (series.com_margin_m > 0.02).all() and (series.zmp_margin_m > 0.02).all()
    assert np.nanmax(series.torque_ratio) < 0.5 and np.abs(series.velocity_ratio).max() < 1e-9
    assert series.residual_n.max() < 1e-3


def test_floating_clip_has_no_support(robot):
    motion = standing(robot)
    lifted = RobotMotion(motion.root_pos + [0, 0, 0.3], motion.root_quat_wxyz, motion.q)
    series = physical_series(lifted, robot=robot)
    assert np.isneginf(series.com_margin_m).all() and np.isneginf(series.zmp_margin_m).all()
    assert np.isfinite(series.torque_ratio).all()  # joint torques without contact forces


@pytest.mark.parametrize("frames", [1, 2, 5])
def test_short_clips(robot, frames):
    series = physical_series(standing(robot, frames), robot=robot)
    assert series.num_frames == frames and np.isfinite(series.torque_ratio).all()


def test_missing_motor_gives_nan(robot, monkeypatch):
    import beat2g1.dynamics.series as series_module
    names = list(robot.joint_names)
    names[0] = "left_hip_unknown_joint"
    limits = motor_limits(tuple(names))
    assert limits.missing == ("left_hip_unknown_joint",) and np.isnan(limits.effort_n_m[0])
    monkeypatch.setattr(series_module, "motor_limits", lambda _names: limits)
    series = physical_series(standing(robot, 10), robot=robot)
    assert np.isnan(series.torque_ratio[:, 0]).all() and np.isfinite(series.torque_ratio[:, 1:]).all()
    assert series.missing_joints == ("left_hip_unknown_joint",)


def test_changed_asset_is_refused(robot, tmp_path):
    copy = tmp_path / "g1.xml"
    copy.write_bytes(robot.asset.mjcf_path.read_bytes())
    fake = dataclasses.replace(robot, asset=dataclasses.replace(robot.asset, mjcf_path=copy, sha256="0" * 64))
    with pytest.raises(RobotAssetError, match="g1.xml: the robot asset changed on disk"):
        dynamics_model(fake)


def test_config_is_recorded():
    record = DynamicsConfig().to_dict()
    assert record["window_frames"] == 7 and record["friction_mu"] == 0.8
    assert record["cutoff_hz_at_30fps"] == pytest.approx(4.8, abs=0.05)
    assert "mjlab 1.6.0" in record["motor_table"]
    with pytest.raises(ValueError, match="window_frames: expected an odd number"):
        DynamicsConfig(window_frames=8)
