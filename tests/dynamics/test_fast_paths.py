"""The vectorised paths of beat2g1.dynamics against direct references: margins against segment distances to
an explicit hull, the statics of the contact torques against pinocchio's rnea with external forces, and
DAQP called directly against qpsolvers' interface to it."""

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers

from beat2g1.dynamics import dynamics_model
from beat2g1.dynamics.support import hull_vertices, support_margin, support_margins
from beat2g1.dynamics.wrench import EPSILON, contact_joint_torques, foot_constraints, split_wrenches, wrench_maps
from beat2g1.robot import fk
from tests.conftest import random_motion


def _segment_distance(x, a, b):
    ab = b - a
    s = np.clip(np.dot(x - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return np.linalg.norm(x - (a + s * ab))


def _reference_margin(points, x):
    """Depth inside / minus the distance outside of the hull of ``points``, from its explicit edges."""
    hull = points[hull_vertices(points)]
    edges = list(zip(hull, np.roll(hull, -1, axis=0), strict=True))
    distance = min(_segment_distance(x, a, b) for a, b in edges)
    inside = all((b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0]) >= 0.0 for a, b in edges)
    return distance if inside else -distance


def test_margins_match_explicit_hull_distances():
    rng = np.random.default_rng(7)
    frames = 300
    points = rng.normal(size=(frames, 8, 2)) * 0.1
    active = rng.random((frames, 8)) > 0.35
    active[:, 0] |= ~active.any(axis=1)           # at least one point,
    active[:3] = False                            # except for three frames without support
    queries = rng.normal(size=(frames, 2, 2)) * 0.12
    queries[5, 1] = points[5, 0]                  # on a vertex
    queries[6, 0] = np.nan
    margins = support_margins(points, active, queries)
    assert np.isneginf(margins[:3]).all() and np.isnan(margins[6, 0]) and margins[5, 1] == pytest.approx(0.0)
    for t in range(3, frames):
        on = points[t, active[t]]
        for k in range(2):
            if t == 6 and k == 0:
                continue
            if on.shape[0] == 1:                  # a point or a segment: minus the distance to it
                expected = -np.linalg.norm(queries[t, k] - on[0])
            elif on.shape[0] == 2:
                expected = -_segment_distance(queries[t, k], on[0], on[1])
            else:
                expected = _reference_margin(on, queries[t, k])
            assert margins[t, k] == pytest.approx(expected, abs=1e-12), (t, k)
    np.testing.assert_array_equal(support_margin(points, active, queries[:, 1]), margins[:, 1])


def test_contact_joint_torques_equal_rnea_with_external_forces(robot):
    """J_f^T w_f from the hinge axes equals rnea(q, v, a) - rnea(q, v, a, fext) for wrenches on both feet."""
    root, quat, q = random_motion(robot, 12, seed=11)
    rng = np.random.default_rng(1)
    poses = fk(root, quat, q, robot, sole_points=False)
    world = rng.normal(size=(12, 2, 6)) * [60, 60, 200, 10, 10, 5]
    ours = contact_joint_torques(robot, poses.rotations, poses.positions, world)
    dyn = dynamics_model(robot)
    data, qpin = dyn.data(), dyn.qpos(root, quat, q)
    for t in range(12):
        v, a = rng.normal(size=35), rng.normal(size=35)
        fext = pin.StdVec_Force()
        for _ in range(dyn.model.njoints):
            fext.append(pin.Force.Zero())
        for f, joint in enumerate(dyn.foot_joints):
            rotation, position = poses.rotations[t, robot.foot_bodies[f]], poses.positions[t, robot.foot_bodies[f]]
            force, moment = world[t, f, :3], world[t, f, 3:] - np.cross(position, world[t, f, :3])
            fext[joint] = pin.Force(rotation.T @ force, rotation.T @ moment)   # foot body frame, at its origin
        free = pin.rnea(dyn.model, data, qpin[t], v, a)[6:]
        loaded = pin.rnea(dyn.model, data, qpin[t], v, a, fext)[6:]
        np.testing.assert_allclose(ours[t], free - loaded, rtol=0, atol=1e-9)
    assert (ours[:, [robot.joint_index("left_elbow_joint"), robot.joint_index("waist_yaw_joint")]] == 0).all()


def test_split_matches_qpsolvers(robot):
    """Grouped assembly + direct DAQP gives the split qpsolvers' DAQP interface gives, frame by frame."""
    rng = np.random.default_rng(3)
    frames = 60
    rotation = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(frames * 2)]).reshape(frames, 2, 3, 3)
    rotation *= np.sign(np.linalg.det(rotation))[..., None, None]
    centre = rng.normal(size=(frames, 2, 3)) * 0.1
    maps = wrench_maps(rotation, centre)
    required = np.column_stack([rng.normal(size=(frames, 2)) * 30, 320 + rng.normal(size=frames) * 40,
                                rng.normal(size=(frames, 3)) * 20])
    contact = rng.random((frames, 2)) > 0.3
    contact[:4] = False
    required[4] = np.nan
    constraints = np.stack([foot_constraints(0.09, 0.026, 0.8)] * 2)
    wrenches, residual = split_wrenches(required, maps, contact, constraints)
    assert (wrenches[:4] == 0).all() and np.isnan(wrenches[4]).all() and np.isnan(residual[4]).all()
    for t in range(5, frames):
        on = np.flatnonzero(contact[t])
        if on.size == 0:
            continue
        block = np.concatenate([maps[t, f] for f in on], axis=1)
        g = np.kron(np.eye(on.size), constraints[0])
        expected = qpsolvers.solve_qp(block.T @ block + EPSILON * np.eye(6 * on.size), -block.T @ required[t],
                                      g, np.zeros(g.shape[0]), solver="daqp")
        np.testing.assert_allclose(wrenches[t, on].ravel(), expected, rtol=0, atol=1e-6)  # DAQP primal_tol
        assert (wrenches[t, np.flatnonzero(~contact[t])] == 0).all()
    stacked = np.concatenate([maps[:, 0], maps[:, 1]], axis=2)
    np.testing.assert_allclose(residual[5:], np.einsum("tik,tk->ti", stacked[5:], wrenches[5:].reshape(-1, 12))
                               - required[5:], atol=1e-12)


def test_sole_pairs_are_enough_for_two_parallelograms():
    """Two adjacent sides per sole and the pairs across give the margins of all 28 pairs."""
    from beat2g1.dynamics.series import SOLE_PAIRS
    rng = np.random.default_rng(5)
    frames = 400
    centre, a, b = (rng.normal(size=(frames, 2, 1, 2)) * scale for scale in (0.15, 0.09, 0.03))
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)[None, None, :, :, None]
    corners = (centre + signs[..., 0, :] * a + signs[..., 1, :] * b).reshape(frames, 8, 2)
    active = np.repeat(rng.random((frames, 2)) > 0.25, 4, axis=1)
    queries = rng.normal(size=(frames, 2, 2)) * 0.15
    np.testing.assert_allclose(support_margins(corners, active, queries, SOLE_PAIRS),
                               support_margins(corners, active, queries), rtol=0, atol=1e-12)


def test_support_halfplanes_bound_exactly_the_hull():
    """The half-planes of the sole pairs (edges only) contain exactly the points whose margin is >= 0, and inside
    the hull the nearest half-plane is the margin (an independent computation: support_margins)."""
    from beat2g1.dynamics.series import SOLE_PAIRS
    from beat2g1.dynamics.support import support_halfplanes
    rng = np.random.default_rng(6)
    frames = 400
    centre, a, b = (rng.normal(size=(frames, 2, 1, 2)) * scale for scale in (0.15, 0.09, 0.03))
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)[None, None, :, :, None]
    corners = (centre + signs[..., 0, :] * a + signs[..., 1, :] * b).reshape(frames, 8, 2)
    active = np.repeat(rng.random((frames, 2)) > 0.25, 4, axis=1)
    active[0] = False
    queries = rng.normal(size=(frames, 3, 2)) * 0.15
    normals, offsets = support_halfplanes(corners, active, SOLE_PAIRS)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=2), 1.0)
    slack = (offsets[:, None] - np.einsum("tri,tqi->tqr", normals, queries)).min(axis=2)       # (T, Q)
    margins = support_margins(corners, active, queries, SOLE_PAIRS)
    supported = active.any(axis=1)
    np.testing.assert_array_equal(slack[supported] >= 0.0, margins[supported] >= 0.0)
    inside = supported[:, None] & (margins > 0.0)
    np.testing.assert_allclose(slack[inside], margins[inside], rtol=0, atol=1e-12)
    assert np.isinf(offsets[0]).all()   # no foot down: no constraint
    edges = np.isfinite(offsets[supported]).sum(axis=1)
    assert edges.min() >= 4 and edges.max() <= 8   # one sole's four sides; two soles' hull has at most eight


def test_given_poses_are_used_and_checked(robot):
    from beat2g1.dynamics import physical_series
    from beat2g1.motion import RobotMotion
    motion = RobotMotion(*random_motion(robot, 15, seed=2))
    poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot, sole_points=True)
    given, computed = physical_series(motion, robot=robot, poses=poses), physical_series(motion, robot=robot)
    np.testing.assert_array_equal(given.torque_ratio, computed.torque_ratio)
    np.testing.assert_array_equal(given.com_margin_m, computed.com_margin_m)
    with pytest.raises(ValueError, match="poses: expected fk"):
        physical_series(motion, robot=robot, poses=fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot,
                                                     sole_points=False))
