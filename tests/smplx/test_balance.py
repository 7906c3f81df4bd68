"""The subject's CoM and ZMP (de Leva's segment masses at the mesh's volume centroids) against closed-form cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from beat2g1.smplx import (
    JOINT_NAMES,
    Y_UP_TO_Z_UP,
    JointPoses,
    StandinConfig,
    build_standin_arrays,
    joint_fk,
    load_body_model,
    rest_joints,
    write_standin_body_model,
)
from beat2g1.smplx.balance import (
    FOOT_BREADTH,
    GRAVITY,
    SEGMENT_JOINTS,
    SEGMENTS,
    _soles,
    mass_parts,
    part_volumes,
    subject_balance,
)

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


def test_every_joint_is_flesh_of_one_segment():
    owned = [joint for joints in SEGMENT_JOINTS.values() for joint in joints]
    assert sorted(owned) == sorted(JOINT_NAMES) and set(SEGMENT_JOINTS) == {name for name, *_ in SEGMENTS}


def test_loader_reads_the_optional_faces_and_weights(body, tmp_path):
    assert body.faces.shape[1] == 3 and body.faces.max() < body.num_vertices
    assert body.weights.shape == (body.num_vertices, 55)
    arrays = {k: v for k, v in build_standin_arrays().items() if k not in ("f", "weights")}
    np.savez(tmp_path / "bare.npz", **arrays)
    bare = load_body_model(tmp_path / "bare.npz")
    assert bare.faces is None and bare.weights is None
    assert mass_parts(bare, (0.0,)).method.startswith("de Leva between joints")


def _box(lower, upper, middle):
    """A closed, outward-facing box mesh from ``lower`` to ``upper`` with a ring of vertices at height ``middle``
    and its top fanned to a centre vertex (so the vertex mean is not the centroid); faces' parts: 0 below the
    ring, 1 above."""
    (x0, y0, z0), (x1, y1, z1) = lower, upper
    ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    vertices = [(x, y, z) for z in (z0, middle, z1) for x, y in ring] + [(0.5 * (x0 + x1), 0.5 * (y0 + y1), z1)]
    faces, parts = [(0, 2, 1), (0, 3, 2)], [0, 0]                  # bottom, seen from below
    for level in (0, 1):
        for k in range(4):
            a, b = 4 * level + k, 4 * level + (k + 1) % 4
            faces += [(a, b, b + 4), (a, b + 4, a + 4)]
            parts += [level, level]
    faces += [(8 + k, 8 + (k + 1) % 4, 12) for k in range(4)]      # top, fanned
    parts += [1] * 4
    return np.array(vertices, dtype=float), np.array(faces), np.array(parts)


def test_part_volumes_of_a_cut_box_are_the_analytic_halves():
    vertices, faces, parts = _box((0.1, -0.2, 0.3), (0.5, 0.4, 1.3), 0.55)
    rotation = axis_angle(np.array([0.3, -0.5, 0.2]))
    moved = vertices @ rotation.T + [1.0, 2.0, -0.5]
    volume, centroid = part_volumes(moved, faces, parts, 3)
    np.testing.assert_allclose(volume, [0.4 * 0.6 * 0.25, 0.4 * 0.6 * 0.75, 0.0], atol=1e-12)
    expected = np.array([[0.3, 0.1, 0.425], [0.3, 0.1, 0.925]]) @ rotation.T + [1.0, 2.0, -0.5]
    np.testing.assert_allclose(centroid[:2], expected, atol=1e-12)
    assert np.all(np.isnan(centroid[2]))
    # The vertex mean of the upper part is not its centroid (the fan's centre vertex pulls it up).
    upper = np.unique(faces[parts == 1])
    assert abs(vertices[upper, 2].mean() - 0.925) > 0.04
    # Inward-facing: volumes change sign, centroids stay.
    flipped_volume, flipped = part_volumes(moved, faces[:, ::-1], parts, 2)
    np.testing.assert_allclose(flipped_volume, -volume[:2], atol=1e-12)
    np.testing.assert_allclose(flipped, expected, atol=1e-12)


def test_part_volumes_close_a_hole_of_the_mesh():
    vertices, faces, parts = _box((0.0, 0.0, 0.0), (1.0, 2.0, 3.0), 1.0)
    open_top = parts == 0                                          # the lower part alone: its top is a hole
    volume, centroid = part_volumes(vertices, faces[open_top], np.zeros(open_top.sum(), dtype=int), 1)
    np.testing.assert_allclose(volume, [2.0], atol=1e-12)
    np.testing.assert_allclose(centroid[0], [0.5, 1.0, 0.5], atol=1e-12)


def axis_angle(v: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(v)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / theta
    return np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * k @ k


def test_stand_in_parts_are_its_beads_volume_weighted(body):
    """The stand-in's mesh is closed octahedra ("beads", 6 vertices each, volume 4/3 r^3) each skinned to one
    joint: a part's centroid is its beads' centres weighted by r^3, a segment's mass is shared by r^3."""
    arrays = build_standin_arrays(StandinConfig())
    beads = arrays["v_template"].reshape(-1, 6, 3)
    centres = beads.mean(axis=1)
    cubes = np.linalg.norm(beads[:, 0] - centres, axis=1) ** 3
    owner = np.argmax(arrays["weights"], axis=1)[::6]
    parts = mass_parts(body, (0.0,))
    assert parts.method == "mesh volume" and len(parts.joints) == 55
    joints = rest_joints(body, np.zeros(1))
    for q, j in enumerate(parts.joints):
        mine = owner == j
        np.testing.assert_allclose(parts.offsets[q] + joints[j], cubes[mine] @ centres[mine] / cubes[mine].sum(),
                                   atol=1e-12)
    for s, (name, *_, mass, _) in enumerate(SEGMENTS):
        mine = parts.segments == s
        assert parts.masses[mine].sum() == pytest.approx(mass, abs=1e-12)
        ids = [JOINT_NAMES.index(j) for j in SEGMENT_JOINTS[name]]
        shares = np.array([cubes[owner == j].sum() for j in parts.joints[mine]]) / cubes[np.isin(owner, ids)].sum()
        np.testing.assert_allclose(parts.masses[mine], mass * shares, atol=1e-12)


def test_without_a_mesh_the_com_is_de_levas_points_between_joints(body):
    bare = dataclasses.replace(body, faces=None, weights=None)
    betas, human, floor = _standing(bare, 3)
    rng = np.random.default_rng(4)
    poses = 0.3 * rng.standard_normal((3, 55, 3))
    human = joint_fk(rest_joints(bare, betas), poses, np.zeros((3, 3)), z_up=True)
    balance = subject_balance(bare, betas, human, np.ones((3, 2), dtype=bool), floor, FPS)
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    P = human.positions
    expected = sum(mass * (P[:, index[a]] + at * (P[:, index[b]] - P[:, index[a]])) for _, a, b, mass, at in SEGMENTS)
    np.testing.assert_allclose(balance.com_m, expected / sum(m for *_, m, _ in SEGMENTS), atol=1e-12)


def test_the_com_turns_and_moves_with_the_body(body):
    """A rigidly turned and shifted body (global orientation ``R`` about the rest pelvis ``J_0``, translation
    ``t``): its CoM is ``R (c - J_0) + J_0 + t`` of the unturned one's ``c`` (Y-up, then Z-up)."""
    betas = np.zeros(10)
    rest = rest_joints(body, betas)
    rng = np.random.default_rng(7)
    pose = 0.4 * rng.standard_normal((1, 55, 3))
    pose[0, 0] = 0.0
    unturned = joint_fk(rest, pose, np.zeros((1, 3)), z_up=False)
    base = subject_balance(body, betas, unturned, np.ones((1, 2), dtype=bool), 0.0, FPS)
    turn, shift = np.array([0.2, 1.1, -0.3]), np.array([0.3, -0.1, 0.7])
    pose[0, 0] = turn
    human = joint_fk(rest, pose, shift[None], z_up=True)
    moved = subject_balance(body, betas, human, np.ones((1, 2), dtype=bool), 0.0, FPS)
    expected = axis_angle(turn) @ (base.com_m[0] - rest[0]) + rest[0] + shift
    np.testing.assert_allclose(moved.com_m[0], Y_UP_TO_Z_UP @ expected, atol=1e-12)


def test_standing_com_lies_between_the_feet_over_the_soles(body):
    betas, human, floor = _standing(body, 1)
    balance = subject_balance(body, betas, human, np.ones((1, 2), dtype=bool), floor, FPS)
    index = {name: k for k, name in enumerate(JOINT_NAMES)}
    ankles = human.positions[0, [index["left_ankle"], index["right_ankle"]]]
    assert abs(balance.com_m[0, 0] - ankles[:, 0].mean()) < 1e-9      # left-right symmetric: on the midline
    forward = ankles[0, 1] - balance.com_m[0, 1]                       # Z-up: the body faces -y
    H = StandinConfig().height
    assert -0.031 * H < forward < 0.133 * H                            # between heel and toe tip


def test_stand_in_soles_span_its_heel_and_toe_beads(body):
    """The stand-in's sole (module docstring of :mod:`beat2g1.smplx.standin`): heel bead at z = -0.025 H, toe tip
    at +0.127 H from the ankle, both of radius 0.006 H with their lowest vertex on the floor; a 2 cm strip, so the
    breadth is ``FOOT_BREADTH`` times the length, centred on the ankle."""
    H = StandinConfig().height
    corners = _soles(body, (0.0,))
    back, front = -0.031 * H, 0.133 * H
    for sole in corners:
        np.testing.assert_allclose(sorted(set(np.round(sole[:, 2], 12))), [back, front], atol=1e-9)
        np.testing.assert_allclose(sorted(set(np.round(sole[:, 0], 12))),
                                   np.array([-0.5, 0.5]) * FOOT_BREADTH * (front - back), atol=1e-9)
        assert np.all(sole[:, 1] == sole[0, 1]) and -0.039 * H < sole[0, 1] < -0.039 * H + 0.015  # near the floor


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


def test_flesh_in_front_of_the_spine_moves_the_trunk_mass_forward(tmp_path):
    """A closed box of flesh skinned to spine2 in front of it (the stand-in's trunk is beads on the spine line):
    spine2's part centroid is the volume-weighted mean of its beads and the box, so the CoM moves forward."""
    arrays = build_standin_arrays(StandinConfig())
    spine2 = JOINT_NAMES.index("spine2")
    centre = arrays["v_template"][6 * spine2:6 * spine2 + 6].mean(axis=0)
    box, faces, _ = _box(centre + (-0.1, -0.1, 0.02), centre + (0.1, 0.1, 0.14), centre[2] + 0.08)
    count = len(arrays["v_template"])
    weights = np.zeros((len(box), 55))
    weights[:, spine2] = 1.0
    columns = arrays["shapedirs"].shape[2]
    arrays.update(v_template=np.concatenate([arrays["v_template"], box]),
                  shapedirs=np.concatenate([arrays["shapedirs"], np.zeros((len(box), 3, columns))]),
                  J_regressor=np.concatenate([arrays["J_regressor"], np.zeros((55, len(box)))], axis=1),
                  f=np.concatenate([arrays["f"], faces + count]).astype(np.uint32),
                  weights=np.concatenate([arrays["weights"], weights]))
    np.savez(tmp_path / "belly.npz", **arrays)
    belly = load_body_model(tmp_path / "belly.npz")
    parts = mass_parts(belly, (0.0,))
    q = int(np.flatnonzero(parts.joints == spine2)[0])
    beads = arrays["v_template"][:count].reshape(-1, 6, 3)
    mine = np.argmax(arrays["weights"][:count], axis=1)[::6] == spine2
    cubes = 4.0 / 3.0 * np.linalg.norm(beads[mine, 0] - beads[mine].mean(axis=1), axis=1) ** 3
    volume = 0.2 * 0.2 * 0.12
    expected = (cubes @ beads[mine].mean(axis=1) + volume * (centre + (0.0, 0.0, 0.08))) / (cubes.sum() + volume)
    np.testing.assert_allclose(parts.offsets[q] + rest_joints(belly, np.zeros(1))[spine2], expected, atol=1e-12)
    plain = mass_parts(load_body_model(write_standin_body_model(tmp_path / "plain.npz")), (0.0,))
    joints = rest_joints(belly, np.zeros(1))
    forward = [float(p.masses @ (p.offsets[:, 2] + joints[p.joints, 2])) for p in (plain, parts)]
    assert forward[1] - forward[0] > 0.01                          # about 0.08 m x the mid trunk's 16 %
