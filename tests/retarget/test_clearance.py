"""Clearance rows of the protected pairs: the MuJoCo path equals the batched path, the rows are gradients along the
limbs that resolve them, and the distance bounds (bounding spheres, covering spheres, motion since a measurement)
never exceed the exact hull distances."""

import mujoco
import numpy as np

from beat2g1.retarget.clearance import Clearance, protected_pairs
from beat2g1.robot import fk
from beat2g1.robot.collision import collision_pairs, hull_model


def arms_down(robot, frames=3):
    """Standing with the arms hanging close to the thighs (hands within a few cm of the hips)."""
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        qpos[:, 7 + robot.joint_index(f"{side}_shoulder_roll_joint")] = sign * np.linspace(-0.02, 0.05, frames)
        qpos[:, 7 + robot.joint_index(f"{side}_elbow_joint")] = 1.45
        qpos[:, 7 + robot.joint_index(f"{side}_shoulder_pitch_joint")] = 0.05
    return qpos


def test_protected_pairs_are_checked_pairs_between_limbs(robot):
    pairs = protected_pairs(robot, 0.01)
    checked = {tuple(p) for p in collision_pairs(robot).mesh_pairs.tolist()}
    assert {tuple(p) for p in pairs.mesh_pairs.tolist()} <= checked
    assert any("rubber_hand" in n and "hip_roll" in n for n in pairs.names)
    assert any("torso_link" in n and "shoulder_yaw" in n for n in pairs.names)
    assert not any(n.count("left_") == 2 and "elbow" in n and "wrist" in n for n in pairs.names)
    assert np.all(pairs.margins <= 0.01) and np.all(pairs.margins >= 0.0)
    # A hand against a thigh is resolved by its arm alone: no base, waist or leg coordinate moves for it.
    k = next(i for i, n in enumerate(pairs.names) if n.startswith("left_rubber_hand") and "left_hip_roll" in n
             or n.startswith("left_hip_roll") and "left_rubber_hand" in n)
    movers = [(["base"] * 6 + list(robot.joint_names))[j] for j in np.flatnonzero(pairs.columns[k])]
    assert movers and all(name.startswith("left_") and ("shoulder" in name or "elbow" in name or "wrist" in name)
                          for name in movers)


def test_frame_rows_equal_batched_rows_and_are_distance_gradients(robot):
    clearance = Clearance(robot, 0.01, 0.03)
    qpos = arms_down(robot)
    poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=False)
    batched, _ = clearance.measure(poses)
    assert batched.frame.size > 0
    model = hull_model(robot)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for t in range(len(qpos)):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mine = batched.frame == t
        rows = clearance.frame_rows(model, data, batched.pair[mine])
        np.testing.assert_allclose(rows.distance, batched.distance[mine], atol=1e-12)
        np.testing.assert_allclose(rows.jacobian, batched.jacobian[mine], atol=1e-9)
        # Finite differences along a random tangent direction of the coordinates that resolve each pair.
        direction = rng.normal(size=model.nv) * 1e-6 * clearance.pairs.columns[rows.pair].max(axis=0)
        moved = qpos[t].copy()
        mujoco.mj_integratePos(model, moved, direction, 1.0)
        after = fk(moved[None, :3], moved[None, 3:7], moved[None, 7:], robot, sole_points=False)
        again = clearance.rows(after, np.zeros(len(rows.pair), dtype=int), rows.pair)
        separated = np.abs(rows.distance) > 1e-4
        np.testing.assert_allclose((again.distance - rows.distance)[separated],
                                   (rows.jacobian @ direction)[separated], atol=2e-9)


def test_bounds_never_exceed_the_exact_distances(robot):
    """Along a moving arm: the bounding and covering spheres bound every protected pair's hull distance from below,
    so do the bounds carried from a measurement by the hulls' motion since, and every pair within reach is
    measured exactly."""
    clearance = Clearance(robot, 0.01, 0.005)
    frames = 40
    qpos = np.tile(robot.standing_qpos, (frames, 1))
    wave = np.sin(np.linspace(0.0, 3.0 * np.pi, frames))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        qpos[:, 7 + robot.joint_index(f"{side}_shoulder_roll_joint")] = sign * (0.05 + 0.25 * wave)
        qpos[:, 7 + robot.joint_index(f"{side}_elbow_joint")] = 1.0 + 0.5 * wave
    qpos[:, 7 + robot.joint_index("waist_yaw_joint")] = 0.4 * wave
    poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=False)
    pairs = clearance.pairs.mesh_pairs
    frame, pair = np.divmod(np.arange(frames * len(pairs)), len(pairs))
    exact = clearance.rows(poses, frame, pair).distance.reshape(frames, -1)
    spheres = clearance.sphere_bounds(poses.positions, poses.rotations)
    covers = clearance.distances.cover_gaps(poses.positions[frame], poses.rotations[frame],
                                            pairs[pair]).reshape(frames, -1)
    assert np.all(spheres <= exact + 1e-9) and np.all(covers <= exact + 1e-9)
    assert np.mean(covers > spheres + 0.01) > 0.3        # the covering spheres are much the tighter bound
    reach = clearance.pairs.margins + clearance.activation
    rows, lower = clearance.measure(poses)
    assert np.all(lower <= exact + 1e-9)
    near = np.argwhere(exact < reach)
    assert {tuple(x) for x in near.tolist()} == set(zip(rows.frame.tolist(), rows.pair.tolist(), strict=True))
    # Bounds carried from frame t to t + 1 by the motion in between.
    carried, moved = clearance.measure(_frames(poses, np.arange(1, frames)), _frames(poses, np.arange(frames - 1)),
                                       lower[:-1])
    assert np.all(moved <= exact[1:] + 1e-9)
    assert {tuple(x) for x in np.argwhere(exact[1:] < reach).tolist()} == set(zip(
        carried.frame.tolist(), carried.pair.tolist(), strict=True))


def _frames(poses, frames):
    from beat2g1.robot import BodyPoses
    return BodyPoses(poses.positions[frames], poses.rotations[frames], None, poses.body_names, poses.asset_sha256)
