"""The balance plan (beat2g1.retarget.balance): the filter's own derivative operator, a planned ZMP inside the feet
(checked by the filter's support margins), and its fallbacks (a lean, a shift beyond the legs' reach)."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.dynamics.derivatives import tangent_derivatives
from beat2g1.dynamics.support import support_margins
from beat2g1.retarget.balance import BalanceSpec, cart_table_zmp, lean_mask, plan_balance, savgol_operator

FPS = 30.0


@pytest.mark.parametrize("frames", [2, 5, 7, 40])
def test_savgol_operator_is_the_filters_second_derivative(frames):
    rng = np.random.default_rng(frames)
    q = np.cumsum(rng.normal(0.0, 0.02, (frames, 29)), axis=0)
    root = np.zeros((frames, 3))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1))
    _, acceleration = tangent_derivatives(root, quat, q, FPS, 7, 3)
    np.testing.assert_allclose(savgol_operator(frames, FPS, 7, 3) @ q, acceleration[:, 6:], rtol=0, atol=1e-9)


def _foot(frames: int, centre=(0.0, 0.0)) -> np.ndarray:
    """``(T, 8, 2)`` sole corners: a 0.19 x 0.053 m left sole at ``centre``, the right one far away (not in stance)."""
    half = np.array([0.093, 0.0265])
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    left = np.asarray(centre) + signs * half
    return np.tile(np.concatenate([left, left + [0.0, -5.0]])[None], (frames, 1, 1))


def _com(frames: int, lateral: np.ndarray) -> np.ndarray:
    com = np.zeros((frames, 3))
    com[:, 1], com[:, 2] = lateral, 0.7
    return com


def test_a_swaying_com_gets_a_zmp_inside_the_stance_foot():
    frames = 120
    t = np.arange(frames) / FPS
    com = _com(frames, 0.06 * np.sin(2 * np.pi * 1.0 * t))             # a 1 Hz sway, 6 cm: the ZMP leaves the sole
    corners, stance = _foot(frames), np.tile([True, False], (frames, 1))
    spec = BalanceSpec()
    D = savgol_operator(frames, FPS, 7, 3)
    active = np.repeat(stance, 4, axis=1)
    before = support_margins(corners, active, cart_table_zmp(com, D)[0][:, None])[:, 0]
    assert (before < 0).mean() > 0.5
    plan = plan_balance(com, corners, stance, 0.0, FPS, spec)
    balanced = com.copy()
    balanced[:, :2] += plan.shift
    after = support_margins(corners, active, cart_table_zmp(balanced, D)[0][:, None])[:, 0]
    edge = spec.dynamics.window_frames // 2       # the end windows' extrapolated accelerations are left alone
    assert after[edge:-edge].min() >= spec.zmp_margin_m - 1e-4
    assert plan.infeasible_frames == 0 and plan.reach_frames == 0 and plan.lean_frames == 0 and not plan.fallbacks
    assert plan.constrained_frames == frames - 2 * edge
    assert np.abs(plan.shift).max() <= 0.07


def test_a_balanced_path_is_left_alone():
    frames = 60
    com = _com(frames, np.full(frames, 0.005))
    plan = plan_balance(com, _foot(frames), np.tile([True, False], (frames, 1)), 0.0, FPS, BalanceSpec())
    np.testing.assert_array_equal(plan.shift, 0.0)


def test_a_com_beyond_reach_keeps_its_path_and_says_why():
    frames = 90
    lateral = np.zeros(frames)
    lateral[30:60] = 0.3                       # 30 cm beside the only stance foot for a second
    spec = BalanceSpec()
    plan = plan_balance(_com(frames, lateral), _foot(frames), np.tile([True, False], (frames, 1)), 0.0, FPS, spec)
    assert plan.reach_frames >= 30 and "bears the subject's weight" in plan.fallbacks[0]
    assert np.abs(plan.shift).max() <= spec.max_shift_m


def test_a_sustained_lean_is_a_fallback_and_a_short_one_is_not():
    spec = BalanceSpec()
    margin = np.full(100, 0.02)
    margin[10:20] = -0.05                      # a third of a second
    margin[40:80] = -0.05                      # over a second
    mask = lean_mask(margin, FPS, spec)
    assert not mask[10:20].any() and mask[40:80].all() and mask.sum() == 40
    com = _com(100, np.full(100, 0.2))
    plan = plan_balance(com, _foot(100), np.tile([True, False], (100, 1)), 0.0, FPS, spec, subject_margin=margin)
    assert plan.lean_frames == 40 and "leans on something" in plan.fallbacks[0]


def test_no_stance_no_plan():
    frames = 30
    plan = plan_balance(_com(frames, np.full(frames, 0.3)), _foot(frames), np.zeros((frames, 2), dtype=bool), 0.0,
                        FPS, BalanceSpec())
    np.testing.assert_array_equal(plan.shift, 0.0)
    assert plan.constrained_frames == 0
