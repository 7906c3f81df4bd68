"""joint_fk against a naive per-frame per-joint reference, closed-form cases and the Y-up -> Z-up conversion."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import beat2g1.smplx.kinematics as kinematics
from beat2g1.smplx import (
    HEAD,
    JOINT_NAMES,
    LEFT_ANKLE,
    LEFT_ELBOW,
    LEFT_EYE,
    LEFT_FOOT,
    LEFT_WRIST,
    PARENTS,
    PELVIS,
    RIGHT_ANKLE,
    RIGHT_FOOT,
    Y_UP_TO_Z_UP,
    StandinConfig,
    axis_angle_to_matrix,
    build_standin_arrays,
    joint_fk,
    standin_rest_joints,
    standing_trans,
)

H = StandinConfig().height
TOLERANCE = 1e-12


def naive_fk(rest, poses, trans):
    """smplx.md §3 literally: per frame, per joint, scipy Rotation.from_rotvec (Y-up)."""
    frames = poses.shape[0]
    positions, rotations = np.zeros((frames, 55, 3)), np.zeros((frames, 55, 3, 3))
    for t in range(frames):
        for i in range(55):
            local = Rotation.from_rotvec(poses[t, 3 * i:3 * i + 3]).as_matrix()
            if i == 0:
                rotations[t, 0], positions[t, 0] = local, rest[0] + trans[t]
            else:
                p = PARENTS[i]
                rotations[t, i] = rotations[t, p] @ local
                positions[t, i] = positions[t, p] + rotations[t, p] @ (rest[i] - rest[p])
    return positions, rotations


@pytest.fixture(scope="module")
def rest():
    arrays = build_standin_arrays()
    betas = np.random.default_rng(5).normal(size=400)
    return arrays["J_regressor"] @ (arrays["v_template"] + arrays["shapedirs"] @ betas)


def random_motion(frames, seed=0):
    rng = np.random.default_rng(seed)
    poses = rng.normal(0.0, 0.8, (frames, 165))
    poses[0] = 0.0  # exact zero angles: identity, no NaN
    poses[1, ::3] = 1e-200  # tiny angles
    poses[2, :3] = (np.pi, 0.0, 0.0)
    poses[3, 3:6] = (0.0, 0.0, 2 * np.pi + 0.1)  # beyond 2 pi
    trans = rng.normal(0.0, 1.0, (frames, 3)) + (0.0, 1.2, 0.0)
    return poses, trans


def test_matches_naive_reference(rest):
    poses, trans = random_motion(50)
    positions, rotations = naive_fk(rest, poses, trans)
    native = joint_fk(rest, poses, trans, z_up=False)
    assert not native.z_up and native.num_frames == 50
    assert np.abs(native.positions - positions).max() < TOLERANCE
    assert np.abs(native.rotations - rotations).max() < TOLERANCE
    z_up = joint_fk(rest, poses, trans)
    assert z_up.z_up
    assert np.abs(z_up.positions - positions @ Y_UP_TO_Z_UP.T).max() < TOLERANCE
    assert np.abs(z_up.rotations - Y_UP_TO_Z_UP @ rotations).max() < TOLERANCE


def test_chunking_layouts_and_out(rest, monkeypatch):
    # 53 frames in chunks of 7: a partial last chunk of 4 frames (its scratch views must stay contiguous).
    poses, trans = random_motion(53, seed=1)
    reference = joint_fk(rest, poses, trans)
    monkeypatch.setattr(kinematics, "CHUNK_FRAMES", 7)
    monkeypatch.setattr(kinematics, "_TRANSPOSE_BLOCK", 3)
    chunked = joint_fk(rest, poses, trans)
    np.testing.assert_allclose(chunked.positions, reference.positions, rtol=0, atol=1e-14)
    np.testing.assert_allclose(chunked.rotations, reference.rotations, rtol=0, atol=1e-14)
    as_joints = joint_fk(rest, poses.reshape(53, 55, 3).astype(np.float32), trans)
    float32 = joint_fk(rest, poses.astype(np.float32), trans)
    np.testing.assert_array_equal(as_joints.positions, float32.positions)
    reused = joint_fk(rest, poses, trans, out=float32)
    assert reused.positions.base is float32.positions.base
    np.testing.assert_array_equal(reused.positions, chunked.positions)
    np.testing.assert_array_equal(reused.rotations, chunked.rotations)


def test_single_frame_is_not_special(rest):
    poses, trans = random_motion(5, seed=2)
    one = joint_fk(rest, poses[4:5], trans[4:5])
    np.testing.assert_allclose(one.positions[0], joint_fk(rest, poses, trans).positions[4], atol=1e-15)


def test_elbow_rotation_closed_form():
    rest = standin_rest_joints()
    poses = np.zeros((1, 165))
    poses[0, 3 * LEFT_ELBOW:3 * LEFT_ELBOW + 3] = (0.0, np.pi / 2, 0.0)  # +90 deg about the model y axis
    result = joint_fk(rest, poses, np.zeros((1, 3)), z_up=False)
    forearm = rest[LEFT_WRIST, 0] - rest[LEFT_ELBOW, 0]
    assert forearm == pytest.approx(0.146 * H)
    np.testing.assert_allclose(result.positions[0, LEFT_ELBOW], rest[LEFT_ELBOW], atol=1e-15)
    # R_y(90) maps +x to -z: the forearm now points backwards.
    np.testing.assert_allclose(result.positions[0, LEFT_WRIST], rest[LEFT_ELBOW] + (0.0, 0.0, -forearm), atol=1e-15)
    np.testing.assert_allclose(result.rotations[0, LEFT_WRIST], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    untouched = [j for j in range(55) if j not in (LEFT_WRIST, *range(25, 40))]
    np.testing.assert_allclose(result.positions[0, untouched], rest[untouched], atol=1e-15)


def test_global_orient_pivots_about_the_pelvis():
    rest = standin_rest_joints()
    trans = np.array([[0.3, 1.2, -0.4], [0.3, 1.2, -0.4]])
    poses = np.zeros((2, 165))
    poses[0, :3] = (0.0, np.pi, 0.0)  # turn around
    poses[1, :3] = (np.pi / 2, 0.0, 0.0)  # lie down (pitch 90 deg about x)
    result = joint_fk(rest, poses, trans, z_up=False)
    np.testing.assert_allclose(result.positions[:, PELVIS], rest[PELVIS] + trans, atol=1e-15)
    for t in range(2):
        R = Rotation.from_rotvec(poses[t, :3]).as_matrix()
        about_pelvis = rest[PELVIS] + trans[t] + (rest - rest[PELVIS]) @ R.T
        np.testing.assert_allclose(result.positions[t], about_pelvis, atol=1e-14)
    about_origin = rest @ Rotation.from_rotvec(poses[1, :3]).as_matrix().T + trans[1]
    assert np.abs(result.positions[1] - about_origin).max() > 0.3  # (I - R) J_0 with J_0 = (0, -0.35, 0)


def test_standing_body_after_y_up_to_z_up():
    rest = standin_rest_joints()
    poses, trans = np.zeros((1, 165)), standing_trans()[None]
    native = joint_fk(rest, poses, trans, z_up=False)
    result = joint_fk(rest, poses, trans, z_up=True)
    p = result.positions[0]
    ankles, toes = p[[LEFT_ANKLE, RIGHT_ANKLE]], p[[LEFT_FOOT, RIGHT_FOOT]]
    np.testing.assert_allclose(ankles[:, 2], 0.039 * H, atol=1e-12)  # feet at the bottom, floor z = 0
    np.testing.assert_allclose(toes[:, 2], 0.012 * H, atol=1e-12)
    others = [j for j in range(55) if j not in (LEFT_ANKLE, RIGHT_ANKLE, LEFT_FOOT, RIGHT_FOOT)]
    assert p[others, 2].min() > ankles[:, 2].max()
    assert p[HEAD, 2] > p[:22, 2].max() - 1e-12 and p[LEFT_EYE, 2] == p[:, 2].max()  # head on top
    for j, name in enumerate(JOINT_NAMES):
        assert (p[j, 0] > 0) == name.startswith("left_") or p[j, 0] == 0.0, name  # left = +x
    assert np.all(toes[:, 1] < ankles[:, 1]) and p[LEFT_EYE, 1] < p[HEAD, 1]  # facing -y
    np.testing.assert_allclose(result.rotations[0], np.broadcast_to(Y_UP_TO_Z_UP, (55, 3, 3)), atol=1e-15)
    np.testing.assert_allclose(result.positions, native.positions @ Y_UP_TO_Z_UP.T, atol=1e-15)


def test_naive_root_rotation_is_wrong_and_option_a_is_right(rest):
    poses, trans = random_motion(20, seed=3)
    correct = joint_fk(rest, poses, trans, z_up=True)
    R = Y_UP_TO_Z_UP
    rotated = poses.copy()
    rotated[:, :3] = Rotation.from_matrix(R @ Rotation.from_rotvec(poses[:, :3]).as_matrix()).as_rotvec()
    naive = joint_fk(rest, rotated, trans @ R.T, z_up=False)
    shift = naive.positions - correct.positions
    np.testing.assert_allclose(shift, np.broadcast_to((np.eye(3) - R) @ rest[PELVIS], shift.shape), atol=1e-12)
    assert np.linalg.norm((np.eye(3) - R) @ rest[PELVIS]) > 0.3  # naive - correct = (I - R) J_0
    np.testing.assert_allclose(naive.rotations, correct.rotations, atol=1e-12)  # only positions go wrong
    option_a = joint_fk(rest, rotated, (trans + rest[PELVIS]) @ R.T - rest[PELVIS], z_up=False)
    np.testing.assert_allclose(option_a.positions, correct.positions, atol=1e-12)


def test_axis_angle_to_matrix():
    rng = np.random.default_rng(4)
    aa = rng.normal(0.0, 2.0, (500, 3))
    aa[0], aa[1], aa[2] = 0.0, 1e-300, (np.pi, 0.0, 0.0)
    aa[3] = aa[4] / np.linalg.norm(aa[4]) * (2 * np.pi - 1e-9)
    matrices = axis_angle_to_matrix(aa)
    np.testing.assert_allclose(matrices, Rotation.from_rotvec(aa).as_matrix(), atol=5e-15)
    np.testing.assert_array_equal(matrices[0], np.eye(3))
    assert axis_angle_to_matrix(aa.reshape(5, 100, 3)).shape == (5, 100, 3, 3)
    with pytest.raises(ValueError, match=r"axis_angle: expected shape \(\.\.\., 3\)"):
        axis_angle_to_matrix(np.zeros((4, 4)))


def test_bad_inputs(rest):
    poses, trans = random_motion(4)
    with pytest.raises(ValueError, match=r"rest_joints: expected shape \(55, 3\)"):
        joint_fk(rest[:54], poses, trans)
    bad_rest = rest.copy()
    bad_rest[3, 0] = np.nan
    with pytest.raises(ValueError, match=r"rest_joints: 1 NaN/inf"):
        joint_fk(bad_rest, poses, trans)
    with pytest.raises(ValueError, match=r"poses: expected shape \(T, 165\), got \(4, 164\)"):
        joint_fk(rest, poses[:, :164], trans)
    with pytest.raises(ValueError, match=r"poses: expected shape \(T, 55, 3\)"):
        joint_fk(rest, poses.reshape(4, 5, 33), trans)
    bad = poses.copy()
    bad[2, 7] = np.inf
    with pytest.raises(ValueError, match=r"poses: 1 NaN/inf values in 1 frames \(first at frame 2\)"):
        joint_fk(rest, bad, trans)
    with pytest.raises(ValueError, match=r"trans: expected shape \(4, 3\)"):
        joint_fk(rest, poses, trans[:3])
    with pytest.raises(ValueError, match=r"poses: expected at least one frame"):
        joint_fk(rest, poses[:0], trans[:0])
    with pytest.raises(ValueError, match=r"out: expected a JointPoses .* T = 3"):
        joint_fk(rest, poses[:3], trans[:3], out=joint_fk(rest, poses, trans))
