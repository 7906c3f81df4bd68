import mujoco
import numpy as np
import pytest
from scipy.spatial import cKDTree

from beat2g1.motion import RobotMotion
from beat2g1.robot import fk
from filters import decide
from filters.self_collision import link_meshes, statistics
from filters.statistics import clip_statistics
from filters.synthetic import HAND_IN_TORSO, gesture_motion, standing_motion, with_joints
from tests.filters.conftest import clip_of


def mujoco_pose(robot, qpos):
    data = mujoco.MjData(robot.model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(robot.model, data)
    return data


def mesh_geoms(robot) -> dict[str, int]:
    model = robot.model
    return {model.mesh(model.geom_dataid[g]).name: g for g in range(model.ngeom)
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH}


def test_mesh_vertices_coincide_with_mujoco_at_a_random_pose(robot):
    rng = np.random.default_rng(7)
    quat = rng.normal(size=4)
    qpos = np.concatenate([[0.3, -0.2, 0.9], quat / np.linalg.norm(quat),
                           rng.uniform(robot.joint_lower, robot.joint_upper)])
    data = mujoco_pose(robot, qpos)
    poses = fk(qpos[None, :3], qpos[None, 3:7], qpos[None, 7:], robot)
    model, geoms = robot.model, mesh_geoms(robot)
    meshes = link_meshes(robot)
    assert len(meshes) == len(geoms) == 35
    for mesh in meshes:
        g = geoms[mesh.name]
        assert model.geom_bodyid[g] - 1 == mesh.body
        mine = mesh.vertices @ poses.rotations[0, mesh.body].T + poses.positions[0, mesh.body]
        m = model.geom_dataid[g]
        local = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        theirs = local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        # MuJoCo de-duplicates and re-centres vertices: compare the point sets both ways.
        assert cKDTree(mine).query(theirs)[0].max() < 1e-6, mesh.name
        assert cKDTree(theirs).query(mine)[0].max() < 1e-6, mesh.name


def test_standing_pose_collides_with_nothing_and_excludes_structural_contacts(robot, checker, config):
    stats = statistics(clip_of(standing_motion(3, robot), robot), config.self_collision)
    assert stats["self_collision.collision_frames"] == 0 and stats["self_collision.max_depth_m"] == 0.0
    assert stats["self_collision.worst_pair"] == "" and stats["self_collision.worst_frame"] == -1
    assert set(checker.excluded_link_pairs) == {"left_knee_link|left_ankle_roll_link",
                                                "right_knee_link|right_ankle_roll_link", "waist_yaw_link|torso_link"}
    assert checker.num_link_pairs == 30 * 29 // 2 - 29 - 3
    assert not any(a == robot.body_names[robot.body_parents[robot.body_names.index(b)]]
                   for a, b in (name.split("|") for name in checker.link_pair_names))


def hull_overlap(a: np.ndarray, b: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Overlap of two convex point sets along each unit direction: max_a n.a - min_b n.b (>= depth)."""
    return (a @ directions.T).max(axis=0) - (b @ directions.T).min(axis=0)


def sphere_directions(n: int = 20000) -> np.ndarray:
    k = np.arange(n) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / n), np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])


def world_hull(mesh, poses, t):
    return poses.positions[t, mesh.body] + mesh.hull_vertices @ poses.rotations[t, mesh.body].T


def test_hand_through_torso_has_the_right_pair_and_depth(robot, checker, config):
    motion = with_joints(standing_motion(5, robot), HAND_IN_TORSO, robot=robot)
    clip = clip_of(motion, robot)
    stats = statistics(clip, config.self_collision)
    depth = stats["self_collision.max_depth_m"]
    assert stats["self_collision.worst_pair"] == "torso_link|left_wrist_yaw_link"
    assert stats["self_collision.collision_frames"] == 5 and 0.03 < depth < 0.06
    # Independent 1: MuJoCo's own convex collision of the same two mesh geoms (its GJK/EPA, its mesh loading).
    geoms = mesh_geoms(robot)
    data = mujoco_pose(robot, motion.qpos[0])
    distance = mujoco.mj_geomDistance(robot.model, data, geoms["torso_link"], geoms["left_rubber_hand"], 0.0, None)
    assert abs(-distance - depth) < 1e-3
    # Independent 2: the penetration depth is the minimum over directions of the hulls' overlap.
    meshes = {m.name: m for m in link_meshes(robot)}
    a, b = world_hull(meshes["torso_link"], clip.poses, 0), world_hull(meshes["left_rubber_hand"], clip.poses, 0)
    overlap = hull_overlap(a, b, sphere_directions())
    assert overlap.min() >= depth - 1e-6                              # EPA found the minimum...
    assert overlap.min() - depth < 1e-3                                # ...and no direction does much better
    assert decide(clip_statistics(clip, config), config).failed_filters == ("self_collision",)


def test_accelerated_check_agrees_with_brute_force(robot, checker):
    frames = 240
    motion = gesture_motion(frames, seed=11, robot=robot)
    q = motion.q.copy()
    # Blend into and out of the hand-in-torso pose over frames 60-180: shallow to deep collisions.
    weight = np.clip(1.0 - np.abs(np.arange(frames) - 120) / 60.0, 0.0, 1.0)
    for name, value in HAND_IN_TORSO.items():
        j = robot.joint_index(name)
        q[:, j] = (1 - weight) * q[:, j] + weight * value
    blended = RobotMotion(motion.root_pos, motion.root_quat_wxyz, q)
    poses = fk(blended.root_pos, blended.root_quat_wxyz, blended.q, robot)
    fast, slow = checker.check(poses), checker.check_brute_force(poses)
    assert fast.colliding.sum() > 20                                  # the test does exercise collisions
    np.testing.assert_array_equal(fast.colliding, slow.colliding)
    assert np.abs(fast.depth_m - slow.depth_m).max() < 1e-3
    np.testing.assert_array_equal(fast.pair_depth_m >= 0, slow.pair_depth_m >= 0)
    assert fast.counts["narrow"] < slow.counts["narrow"] / 20          # the culls do skip most pairs


def test_poses_of_another_robot_are_rejected(robot, checker):
    motion = standing_motion(2, robot)
    poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot)
    from dataclasses import replace
    with pytest.raises(ValueError, match="robot asset"):
        checker.check(replace(poses, asset_sha256="0" * 64))


def test_deep_depths_match_an_independent_direction_search(robot, checker):
    # Arms close to the body: hands go deep into the hip shells, where fcl's own EPA is off by centimetres.
    motion = gesture_motion(300, seed=1003, robot=robot, style={"shoulder_roll": (0.12, 0.0),
                                                               "shoulder_pitch": (0.4, -0.2)})
    poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot)
    frames = checker.check(poses)
    deepest = np.argsort(frames.depth_m)[-3:]
    assert frames.depth_m[deepest].min() > 0.05
    sphere = sphere_directions()
    for t in deepest:
        a, b = checker.link_pairs[frames.worst_pair[t]]
        searched = max(hull_overlap(world_hull(m, poses, t), world_hull(n, poses, t), sphere).min()
                       for m in checker.meshes if m.body == a for n in checker.meshes if n.body == b)
        assert -1e-6 <= searched - frames.depth_m[t] < 1e-3, t


def test_triangle_mesh_geometry_sees_the_hand_in_the_torso(robot):
    from filters import SelfCollisionChecker
    meshes = SelfCollisionChecker.for_robot(robot, "mesh")
    assert "waist_yaw_link|torso_link" not in meshes.excluded_link_pairs   # the meshes do not touch there
    motion = with_joints(standing_motion(2, robot), HAND_IN_TORSO, robot=robot)
    frames = meshes.check(fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot))
    assert frames.colliding.all()
    assert {meshes.link_pair_names[k] for k in frames.worst_pair} == {"torso_link|left_wrist_yaw_link"}
    standing = standing_motion(2, robot)
    assert not meshes.check(fk(standing.root_pos, standing.root_quat_wxyz, standing.q, robot)).colliding.any()


def test_cached_checkers_are_per_thread_and_bounded(robot, checker, monkeypatch):
    """A checker's fcl objects and MjData are mutable: threads never share one, and the cache is bounded."""
    import threading

    from filters import self_collision

    for_robot = self_collision.SelfCollisionChecker.for_robot
    assert for_robot(robot) is checker                                        # same thread: cached
    other = []
    thread = threading.Thread(target=lambda: other.append(for_robot(robot)))
    thread.start()
    thread.join()
    assert other[0] is not checker and other[0].meshes is checker.meshes    # its own mutable parts, shared meshes
    monkeypatch.setattr(self_collision, "CHECKERS_PER_THREAD", 1)
    thread = threading.Thread(target=lambda: other.extend(
        [for_robot(robot), for_robot(robot, pairs=self_collision.PAIR_POLICIES[1]), for_robot(robot),
         len(self_collision._THREAD.checkers)]))
    thread.start()
    thread.join()
    assert other[1] is not other[3] and other[4] == 1                       # the oldest was dropped
