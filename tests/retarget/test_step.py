"""The lean IK step against mink's own ``solve_ik`` on the same QP, and the SE(3) residuals against mink's tasks."""

import daqp
import mink
import mujoco
import numpy as np
import pytest

from beat2g1.retarget.se3 import frame_error, frame_jacobian, se3_ljacinv
from beat2g1.retarget.step import FrameTasks, LeanStep, StepInfeasible
from beat2g1.robot import fk
from beat2g1.robot.jacobians import body_jacobians, centre_of_mass, com_jacobians, point_jacobians
from beat2g1.rotations import matrix_to_quat_wxyz
from tests.conftest import random_motion

BODIES = ("pelvis", "torso_link", "left_ankle_roll_link", "right_ankle_roll_link", "left_elbow_link",
          "right_wrist_yaw_link")


def test_batched_jacobians_equal_mujoco(robot):
    root, quat, q = random_motion(robot, 6, seed=3)
    poses = fk(root, quat, q, robot)
    model, data = robot.model, mujoco.MjData(robot.model)
    bodies = np.arange(robot.num_bodies)
    jac_pos, jac_rot = body_jacobians(robot, poses, bodies)
    rng = np.random.default_rng(0)
    offsets = rng.normal(0.0, 0.1, (6, bodies.size, 3))
    points = poses.positions + offsets
    jac_points = point_jacobians(robot, poses, bodies, points)
    for t in range(6):
        data.qpos[:] = np.concatenate([root[t], quat[t], q[t]])
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        for b in bodies:
            p, r = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacBody(model, data, p, r, b + 1)
            np.testing.assert_allclose(jac_pos[t, b], p, atol=1e-12)
            np.testing.assert_allclose(jac_rot[t, b], r, atol=1e-12)
            mujoco.mj_jac(model, data, p, r, points[t, b], b + 1)
            np.testing.assert_allclose(jac_points[t, b], p, atol=1e-12)


def test_centre_of_mass_and_its_jacobian_equal_mujoco(robot):
    root, quat, q = random_motion(robot, 6, seed=4)
    poses = fk(root, quat, q, robot)
    com, jacobian = com_jacobians(robot, poses)
    np.testing.assert_array_equal(centre_of_mass(robot, poses), com)
    model, data = robot.model, mujoco.MjData(robot.model)
    expected = np.zeros((3, model.nv))
    for t in range(6):
        data.qpos[:] = np.concatenate([root[t], quat[t], q[t]])
        mujoco.mj_forward(model, data)
        mujoco.mj_jacSubtreeCom(model, data, expected, 1)
        np.testing.assert_allclose(com[t], data.subtree_com[1], atol=1e-12)
        np.testing.assert_allclose(jacobian[t], expected, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.3, 2.5])
def test_frame_error_and_jacobian_equal_minks(robot, angle):
    root, quat, q = random_motion(robot, 1, seed=5)
    configuration = mink.Configuration(robot.model, np.concatenate([root[0], quat[0], q[0]]))
    poses = fk(root, quat, q, robot)
    rng = np.random.default_rng(1)
    for name in BODIES:
        b = robot.body_index(name)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        frame = np.concatenate([matrix_to_quat_wxyz(poses.rotations[0, b]), poses.positions[0, b]])
        twist = mink.SE3.exp(np.concatenate([rng.normal(0.0, 0.05, 3), angle * axis]))
        target = mink.SE3(wxyz_xyz=frame) @ twist
        task = mink.FrameTask(name, "body", position_cost=1.0, orientation_cost=1.0)
        task.set_target(target)
        jac_pos, jac_rot = body_jacobians(robot, poses, np.array([b]))
        error = frame_error(frame[:4], frame[4:], target.wxyz_xyz[:4], target.wxyz_xyz[4:], poses.rotations[0, b])
        np.testing.assert_allclose(error, task.compute_error(configuration), atol=1e-12)
        np.testing.assert_allclose(frame_jacobian(error, poses.rotations[0, b], jac_pos[0, 0], jac_rot[0, 0]),
                                   task.compute_jacobian(configuration), atol=1e-11)


def test_se3_left_jacobian_inverse_inverts_minks_left_jacobian():
    rng = np.random.default_rng(2)
    for scale in (1e-10, 0.1, 1.0, 3.0):
        xi = rng.normal(size=6) * scale
        np.testing.assert_allclose(se3_ljacinv(xi) @ mink.SE3.ljac(xi), np.eye(6), atol=1e-9)


def _problem(robot, seed):
    """A configuration, frame tasks with targets off by centimetres and degrees, and mink's limits."""
    root, quat, q = random_motion(robot, 1, seed=seed)
    q = np.clip(q, robot.joint_lower + 0.05, robot.joint_upper - 0.05)
    qpos = np.concatenate([root[0], quat[0], q[0]])
    configuration = mink.Configuration(robot.model, qpos)
    rng = np.random.default_rng(seed)
    tasks, targets = [], []
    for k, name in enumerate(BODIES):
        task = mink.FrameTask(name, "body", position_cost=[10.0, 8.0, 6.0][k % 3], orientation_cost=[3.0, 0.5][k % 2],
                              lm_damping=1e-2)
        target = configuration.get_transform_frame_to_world(name, "body") @ mink.SE3.exp(
            np.concatenate([rng.normal(0.0, 0.03, 3), rng.normal(0.0, 0.1, 3)]))
        task.set_target(target)
        tasks.append(task)
        targets.append(target.wxyz_xyz)
    posture_cost = np.zeros(robot.model.nv)
    posture_cost[6:] = rng.uniform(0.01, 0.5, 29)
    posture = mink.PostureTask(robot.model, cost=posture_cost)
    posture_target = qpos.copy()
    posture_target[7:] += rng.normal(0.0, 0.2, 29)
    posture.set_target(posture_target)
    velocity = rng.uniform(5.0, 30.0, 29)
    limits = [mink.ConfigurationLimit(robot.model), mink.VelocityLimit(robot.model, dict(zip(
        robot.joint_names, velocity.tolist(), strict=True)))]
    step = LeanStep(robot.model, FrameTasks(np.array([robot.body_index(n) + 1 for n in BODIES]),
                                            np.array([t.cost for t in tasks]), 1e-2), posture_cost, 1e-3,
                    velocity=velocity)
    return configuration, tasks, np.array(targets), posture, posture_target, limits, step


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("held", [(), (2,), (2, 3)])
def test_lean_step_equals_mink_solve_ik(robot, seed, held):
    configuration, tasks, targets, posture, posture_target, limits, step = _problem(robot, seed)
    dt = 1.0 / 30.0
    active = np.array([k not in held for k in range(len(tasks))])
    constraints = [tasks[k] for k in held]
    reference = mink.solve_ik(configuration, [t for k, t in enumerate(tasks) if active[k]] + [posture], dt, "daqp",
                              damping=1e-3, limits=limits, constraints=constraints or None) * dt
    error, jacobian = step.residuals(configuration.data, targets)
    H, c = step.objective(configuration.q, error, jacobian, step.tasks.costs * active[:, None], posture_target[7:])
    low, high = step.bounds(configuration.q, dt)
    equality = (jacobian[list(held)].reshape(-1, robot.model.nv), -error[list(held)].reshape(-1)) if held else None
    mine = step.solve(H, c, low, high, equality=equality)
    np.testing.assert_allclose(mine, reference, atol=1e-9)
    # Some joint speed or position bound is active, so the bounds are exercised.
    assert np.any(np.isclose(np.abs(mine[6:]), np.minimum(np.abs(low[6:]), np.abs(high[6:])), atol=1e-12)) \
        or seed != 0 or held


def test_lean_step_reports_an_infeasible_hold(robot):
    configuration, tasks, targets, posture, posture_target, limits, step = _problem(robot, 0)
    targets[2, 4:] += [0.5, 0.0, 0.0]   # feet held 0.5 m further apart than they are: beyond one frame's joint speeds
    error, jacobian = step.residuals(configuration.data, targets)
    H, c = step.objective(configuration.q, error, jacobian, step.tasks.costs, posture_target[7:])
    low, high = step.bounds(configuration.q, 1.0 / 30.0)
    held = (jacobian[[2, 3]].reshape(-1, robot.model.nv), -error[[2, 3]].reshape(-1))
    with pytest.raises(StepInfeasible, match="exit flag"):
        step.solve(H, c, low, high, equality=held)


def test_the_kkt_solve_stands_in_for_daqp_only_where_it_meets_every_bound(robot):
    configuration, tasks, targets, posture, posture_target, limits, step = _problem(robot, 1)
    error, jacobian = step.residuals(configuration.data, targets)
    rows = np.arange(6)[:, None]
    cost = step.tasks.costs * (rows < 2) + step.tasks.costs * (rows > 3)
    H, c = step.objective(configuration.q, error, jacobian, cost, posture_target[7:])
    held = (jacobian[[2, 3]].reshape(-1, robot.model.nv), -error[[2, 3]].reshape(-1))
    wide = np.full(robot.model.nv, 1e3)
    free = step.solve(H, c, -wide, wide, equality=held)
    assert step.calls == {"kkt": 1, "daqp": 0}
    reference = daqp.solve(H, c, held[0], np.r_[wide, held[1]], np.r_[-wide, held[1]],
                           np.r_[np.zeros(robot.model.nv), np.full(len(held[1]), 5)].astype(np.int32))[0]
    np.testing.assert_allclose(free, reference, atol=1e-9)
    tight = 0.5 * np.abs(free).max()        # the unconstrained step misses this bound: DAQP solves it
    bounded = step.solve(H, c, np.full(robot.model.nv, -tight), np.full(robot.model.nv, tight), equality=held)
    assert step.calls == {"kkt": 1, "daqp": 1}
    assert np.all(np.abs(bounded) <= tight + 1e-9)
    np.testing.assert_allclose(held[0] @ bounded, held[1], atol=1e-9)
