"""The subject's CoM and ZMP (de Leva's segments on the SMPL-X joints) against closed-form cases."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.smplx import JOINT_NAMES, JointPoses, joint_fk, load_body_model, rest_joints, write_standin_body_model
from beat2g1.smplx.balance import GRAVITY, SEGMENTS, subject_balance

FPS = 30.0


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    return load_body_model(write_standin_body_model(tmp_path_factory.mktemp("body") / "standin.npz"))


def _standing(body, frames: int):
    """``frames`` of the zero pose (arms out, T-pose), Z-up, soles on z = floor."""
    betas = np.zeros(10)
    rest = rest_joints(body, betas)
    human = joint_fk(rest, np.zeros((frames, 55, 3)), np.zeros((frames, 3)))
    floor = float(body.v_template[:, 1].min())  # Y-up height becomes Z-up height unchanged
    return betas, human, floor


def test_de_leva_mass_fractions_sum_to_one_and_name_smplx_joints():
    assert sum(mass for *_, mass, _ in SEGMENTS) == pytest.approx(1.0, abs=1e-3)
    assert all(a in JOINT_NAMES and b in JOINT_NAMES for _, a, b, _, _ in SEGMENTS)
    assert len(SEGMENTS) == 16


def test_static_pose_zmp_is_com_and_inside_both_feet(body):
    betas, human, floor = _standing(body, 20)
    balance = subject_balance(body, betas, human, np.ones((20, 2), dtype=bool), floor, FPS)
    # Static: no acceleration, so the ZMP is the CoM's floor projection and both margins agree.
    np.testing.assert_allclose(balance.zmp_margin_m, balance.com_margin_m, atol=1e-9)
    assert balance.com_outside_share == 0.0 and balance.zmp_outside_share == 0.0
    assert 0.0 < balance.com_margin_m.min() < 0.2  # inside, but within a foot's reach of the edge


def test_no_planted_foot_is_outside(body):
    betas, human, floor = _standing(body, 10)
    balance = subject_balance(body, betas, human, np.zeros((10, 2), dtype=bool), floor, FPS)
    assert np.all(np.isneginf(balance.com_margin_m)) and balance.com_outside_share == 1.0


def test_com_is_the_mass_weighted_segment_centres(body):
    betas, human, floor = _standing(body, 5)
    balance = subject_balance(body, betas, human, np.ones((5, 2), dtype=bool), floor, FPS)
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    P = human.positions[0]
    expected = sum(mass * (P[index[a]] + at * (P[index[b]] - P[index[a]])) for _, a, b, mass, at in SEGMENTS)
    np.testing.assert_allclose(balance.com_m[0], expected / sum(m for *_, m, _ in SEGMENTS), atol=1e-12)
    # The T-pose is left-right symmetric: the CoM lies on the midline between the ankles.
    ankles = P[[index["left_ankle"], index["right_ankle"]]].mean(axis=0)
    assert abs(balance.com_m[0, 0] - ankles[0]) < 1e-9


def test_uniform_horizontal_acceleration_puts_the_zmp_a_h_over_g_behind_the_com(body):
    """Every segment accelerating at ``a`` along x: ``x_zmp = x_com - a (z_com - z0) / g`` for point masses; the
    Savitzky-Golay second derivative of a quadratic is exact."""
    betas, human, floor = _standing(body, 31)
    acceleration = 0.8  # m/s^2
    t = np.arange(31) / FPS
    moved = JointPoses(human.positions + np.stack([0.5 * acceleration * t**2, 0 * t, 0 * t], 1)[:, None],
                       human.rotations, human.z_up)
    balance = subject_balance(body, betas, moved, np.ones((31, 2), dtype=bool), floor, FPS)
    expected = balance.com_m[:, 0] - acceleration * (balance.com_m[:, 2] - floor) / GRAVITY
    np.testing.assert_allclose(balance.zmp_m[:, 0], expected, atol=1e-9)
    np.testing.assert_allclose(balance.zmp_m[:, 1], balance.com_m[:, 1], atol=1e-9)
    # x is sideways (Z-up: the body faces -y), so the ZMP leaves the midline of the stance.
    assert np.all(balance.zmp_margin_m[5:-5] < balance.com_margin_m[5:-5])
