"""The G1's collision model: its meshes and pairs, hull distances against python-fcl, and the culling bounds."""

from __future__ import annotations

import fcl
import numpy as np
import pytest

from beat2g1.robot import fk, load_g1
from beat2g1.robot.collision import HullDistances, collision_pairs, link_meshes


@pytest.fixture(scope="module")
def robot():
    return load_g1()


@pytest.fixture(scope="module")
def distances(robot):
    return HullDistances(robot)


def _random_poses(robot, frames: int, seed: int = 0):
    """Joint angles uniform within the limits (arms anywhere, often through the body), standing root."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.joint_lower, robot.joint_upper, size=(frames, len(robot.joint_names)))
    root = np.tile(robot.standing_root_position, (frames, 1))
    return fk(root, np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)), q, robot, sole_points=False)


def test_meshes_and_pairs_are_the_documented_ones(robot):
    meshes = link_meshes(robot)
    assert len(meshes) == 35 and len({m.body for m in meshes}) == 30
    pairs = collision_pairs(robot)
    assert len(pairs.link_pairs) == 403 and len(pairs.mesh_pairs) == 544
    assert sorted(pairs.excluded_link_pairs) == sorted([
        "left_knee_link|left_ankle_roll_link", "right_knee_link|right_ankle_roll_link", "waist_yaw_link|torso_link"])
    everything = collision_pairs(robot, "exclude_parent_child")
    assert len(everything.link_pairs) == 435 - 29


def test_hull_distances_match_python_fcl(robot, distances):
    """Signed distances of separated hull pairs equal fcl's GJK distance on the same convex hulls within 0.1 mm (the
    two GJKs' tolerances: 0.014 mm measured), and
    penetrating pairs are exactly those fcl sees colliding."""
    poses = _random_poses(robot, 12)
    pairs = collision_pairs(robot).mesh_pairs
    rng = np.random.default_rng(1)
    rows = rng.integers(0, len(pairs), size=300)
    frames = rng.integers(0, 12, size=300)
    signed, _ = distances.signed(poses.positions[frames], poses.rotations[frames], pairs[rows])
    meshes = link_meshes(robot)

    def placed(mesh, frame):
        rotation = poses.rotations[frame, mesh.body]
        faces = np.column_stack([np.full(len(mesh.hull_faces), 3), mesh.hull_faces]).ravel()
        shape = fcl.Convex(mesh.hull_vertices, len(mesh.hull_faces), faces)
        return fcl.CollisionObject(shape, fcl.Transform(rotation, poses.positions[frame, mesh.body]))

    separated, worst = 0, 0.0
    for k, (row, frame) in enumerate(zip(rows, frames, strict=True)):
        a, b = (placed(meshes[m], frame) for m in pairs[row])
        colliding = fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
        assert colliding == (signed[k] <= 0.0), (k, signed[k])
        if not colliding and signed[k] < 1.0:
            reference = fcl.distance(a, b, fcl.DistanceRequest(), fcl.DistanceResult())
            worst = max(worst, abs(signed[k] - reference))
            separated += 1
    assert separated > 100
    assert worst < 1e-4


def test_culling_bounds_are_lower_bounds(robot, distances):
    poses = _random_poses(robot, 40, seed=2)
    pairs = collision_pairs(robot).mesh_pairs
    frames = np.repeat(np.arange(40), len(pairs))
    rows = np.tile(pairs, (40, 1))
    signed, _ = distances.signed(poses.positions[frames], poses.rotations[frames], rows, distmax=10.0)
    spheres = distances.sphere_gaps(poses.positions[frames], poses.rotations[frames], rows, rowwise=True)
    covers = distances.cover_gaps(poses.positions[frames], poses.rotations[frames], rows)
    assert np.all(spheres <= signed + 1e-9) and np.all(covers <= signed + 1e-9)
    assert np.mean(covers) > np.mean(spheres)  # the covering spheres are the tighter bound


def test_covering_spheres_contain_their_hull(distances):
    """Random points of each convex hull (convex combinations of its vertices) lie in one of its spheres."""
    rng = np.random.default_rng(3)
    for mesh, centres, radii in zip(distances.meshes, distances.cover_centre, distances.cover_radius, strict=True):
        weights = rng.dirichlet(np.full(len(mesh.hull_vertices), 0.05), size=500)
        points = np.concatenate([weights @ mesh.hull_vertices, mesh.hull_vertices])
        inside = np.linalg.norm(points[:, None] - centres[None], axis=-1) <= radii[None] + 1e-9
        assert inside.any(axis=1).all(), mesh.name
