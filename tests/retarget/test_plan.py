"""The feet's plan: stances from planted runs (merged, taps, lent frames), and the targets between them keep a foot
that is within the contact band still (closed-form cases)."""

import numpy as np
import pytest

from beat2g1.retarget.plan import LAND, LIFT, STANCE, TRAVEL, PlanSpec, foot_targets, plan_stances, step_frames

SPEC = PlanSpec()
ANKLE = 0.035
FRAMES = 120


def _runs(*spans, frames=FRAMES):
    planted = np.zeros(frames, dtype=bool)
    for a, b in spans:
        planted[a:b] = True
    return planted


def _walk(step_at: int, distance: float, frames=FRAMES):
    """A foot planted at x = 0, stepping ``distance`` m forward over frames [step_at, step_at + 10), with its
    height: a 6 cm swing bump over the step (subject metres, scaled)."""
    progress = np.clip((np.arange(frames) - step_at) / 10.0, 0.0, 1.0)
    xy = np.column_stack([distance * progress, np.zeros(frames)])
    lift = 0.06 * np.sin(np.pi * progress) ** 2
    return xy, lift


def _targets(xy, lift, planted, spec=SPEC):
    plan = plan_stances(xy, np.zeros(len(xy)), planted, lift, spec)
    position = np.column_stack([xy, ANKLE + lift])
    return plan, foot_targets(plan, position, np.tile(np.eye(3), (len(xy), 1, 1)), ANKLE, spec)


def test_a_step_becomes_two_stances_with_a_lifted_travel_between():
    xy, lift = _walk(50, 0.3)
    plan, feet = _targets(xy, lift, _runs((0, 50), (60, FRAMES)))
    assert len(plan.stances) == 2 and plan.merged == 0 and plan.taps == 0
    np.testing.assert_allclose(plan.stances[0].xy, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(plan.stances[1].xy, [0.3, 0.0], atol=1e-12)
    # The step lasts what its distance needs, borrowed from the stances around it (at most max_lent_frames each).
    need = step_frames(0.3, SPEC)
    assert plan.stances[1].start - plan.stances[0].stop == min(need, 10 + 2 * SPEC.max_lent_frames)
    phases = feet.phase
    assert set(np.unique(phases)) == {STANCE, LIFT, TRAVEL, LAND}
    assert len(feet.steps) == 1
    # Held rows: all six in stance, x, y and the rotation while lifting and landing, none while travelling.
    assert feet.held[phases == STANCE].all() and not feet.held[phases == TRAVEL].any()
    assert (feet.held[phases == LIFT] == [1, 1, 0, 1, 1, 1]).all()


def test_a_foot_within_the_contact_band_never_moves_horizontally():
    xy, lift = _walk(50, 0.3)
    _, feet = _targets(xy, lift, _runs((0, 50), (60, FRAMES)))
    sole = feet.position[:, 2] - ANKLE                        # the flat sole's height over the floor
    speed = np.zeros(FRAMES)                                   # central differences, as the benchmark's detector
    speed[1:-1] = np.linalg.norm(feet.position[2:, :2] - feet.position[:-2, :2], axis=1) / 2.0
    within = sole < 0.02
    assert np.all(speed[within] < 1e-12)
    travelling = feet.phase == TRAVEL
    assert np.all(feet.floor[travelling] >= SPEC.travel_floor_m) and np.all(sole[travelling] >= SPEC.travel_floor_m)
    # The travel covers the path with a smootherstep's speed profile: peak jerk 60 D / T^3 at most (discretised).
    jerk = np.linalg.norm(np.diff(feet.position[:, :2], 3, axis=0), axis=1) * 30.0**3
    frames = travelling.sum() + 1
    assert jerk.max() <= 1.3 * 60.0 * 0.3 / (frames / 30.0) ** 3


def test_a_shuffle_shorter_than_the_merge_distance_is_one_stance_and_a_tap_stays_in_place():
    xy, lift = _walk(50, 0.02)
    low = np.minimum(lift, 0.01)                               # the foot slides 2 cm, 1 cm up at most
    plan, feet = _targets(xy, low, _runs((0, 50), (60, FRAMES)))
    assert len(plan.stances) == 1 and plan.merged == 1
    assert np.all(feet.phase == STANCE)
    plan, feet = _targets(xy, lift, _runs((0, 50), (60, FRAMES)))     # the same, lifted 6 cm: a tap
    assert plan.taps == 1 and len(feet.steps) == 0
    np.testing.assert_allclose(np.ptp(feet.position[:, :2], axis=0), 0.0, atol=1e-12)


def test_a_clip_ending_mid_air_comes_down_with_the_subject():
    xy, lift = _walk(50, 0.3)
    lift[100:] = 0.0                                           # put down at frame 100, too late to count as planted
    _, feet = _targets(xy, lift, _runs((0, 50)))
    assert feet.phase[-1] != STANCE and feet.position[-1, 2] - ANKLE < 0.005
    assert feet.floor[-1] == 0.0


@pytest.mark.parametrize("distance", [0.1, 0.3, 0.6])
def test_step_frames_bound_the_travel_jerk(distance):
    frames = step_frames(distance, SPEC)
    travel = (frames - 2 * SPEC.rise_frames) / 30.0
    assert frames >= SPEC.min_step_frames and 60.0 * distance / travel**3 <= SPEC.step_jerk_m_s3 * 1.0001
