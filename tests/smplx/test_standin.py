"""The stand-in body model: file format, anthropometric skeleton, origin/floor convention, shape directions."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.smplx import (
    HEAD,
    JAW,
    JOINT_NAMES,
    LEFT_ANKLE,
    LEFT_ELBOW,
    LEFT_EYE,
    LEFT_FOOT,
    LEFT_HIP,
    LEFT_KNEE,
    LEFT_SHOULDER,
    LEFT_WRIST,
    NECK,
    NOTICE,
    PARENTS,
    PELVIS,
    RIGHT_EYE,
    RIGHT_SHOULDER,
    StandinConfig,
    build_standin_arrays,
    floor_height,
    load_body_model,
    rest_joints,
    standin_rest_joints,
    standing_trans,
    write_standin_body_model,
)

H = StandinConfig().height


@pytest.fixture(scope="module")
def arrays():
    return build_standin_arrays()


def test_file_format_matches_smplx(arrays):
    V = arrays["v_template"].shape[0]
    assert 300 <= V <= 1500
    expected = {"v_template": ((V, 3), np.float64), "shapedirs": ((V, 3, 400), np.float64),
                "J_regressor": ((55, V), np.float64), "kintree_table": ((2, 55), np.int64),
                "weights": ((V, 55), np.float64), "notice": ((), np.str_)}
    for key, (shape, dtype) in expected.items():
        assert arrays[key].shape == shape and arrays[key].dtype.type is dtype, key
    assert arrays["kintree_table"][0, 0] == 4294967295
    np.testing.assert_array_equal(arrays["kintree_table"][0, 1:], PARENTS[1:])
    np.testing.assert_array_equal(arrays["kintree_table"][1], np.arange(55))
    faces = arrays["f"]
    assert faces.dtype == np.uint32 and faces.ndim == 2 and faces.shape[1] == 3 and faces.max() < V
    assert str(arrays["notice"]) == NOTICE and "NOT SMPL-X" in NOTICE
    np.testing.assert_array_equal(arrays["weights"].sum(axis=1), 1.0)
    regressor = arrays["J_regressor"]
    assert regressor.min() >= 0.0
    np.testing.assert_allclose(regressor.sum(axis=1), 1.0, atol=1e-12)


def test_regressor_reproduces_the_joints(arrays):
    np.testing.assert_allclose(arrays["J_regressor"] @ arrays["v_template"], standin_rest_joints(), atol=1e-12)


def test_deterministic(arrays):
    again = build_standin_arrays()
    for key, value in arrays.items():
        np.testing.assert_array_equal(again[key], value)


def test_origin_and_floor(arrays):
    joints = standin_rest_joints()
    np.testing.assert_allclose(joints[PELVIS], (0.0, -0.35, 0.0), atol=1e-15)
    v = arrays["v_template"]
    assert v[:, 1].min() == pytest.approx(floor_height())
    assert v[:, 1].max() - v[:, 1].min() == pytest.approx(H)
    assert floor_height() == pytest.approx(-(0.560 * H + 0.35))
    np.testing.assert_allclose(standing_trans(), (0.0, 0.560 * H + 0.35, 0.0))
    assert floor_height() == pytest.approx(joints[LEFT_ANKLE, 1] - 0.039 * H)
    assert 1.1 < standing_trans()[1] < 1.4  # BEAT2-like trans height


def test_anthropometric_ratios():
    J = standin_rest_joints() - (0.0, floor_height(), 0.0)  # heights above the floor
    for o in (0, 1):
        assert J[LEFT_HIP + o, 1] == pytest.approx(0.530 * H)
        assert J[LEFT_KNEE + o, 1] == pytest.approx(0.285 * H)
        assert J[LEFT_ANKLE + o, 1] == pytest.approx(0.039 * H)
        assert J[LEFT_SHOULDER + o, 1] == pytest.approx(0.818 * H)
        assert np.linalg.norm(J[LEFT_ELBOW + o] - J[LEFT_SHOULDER + o]) == pytest.approx(0.186 * H)
        assert np.linalg.norm(J[LEFT_WRIST + o] - J[LEFT_ELBOW + o]) == pytest.approx(0.146 * H)
        assert J[LEFT_FOOT + o, 2] > J[LEFT_ANKLE + o, 2] + 0.05 * H  # toe base forward (+z)
    assert J[LEFT_SHOULDER, 0] - J[RIGHT_SHOULDER, 0] == pytest.approx(0.259 * H)
    assert J[LEFT_HIP, 0] - J[LEFT_HIP + 1, 0] == pytest.approx(0.100 * H)  # hip joint centres, not breadth
    assert J[NECK, 1] == pytest.approx(0.870 * H)
    assert J[LEFT_EYE, 1] == pytest.approx(0.936 * H)
    assert J[NECK, 1] < J[HEAD, 1] < J[LEFT_EYE, 1] < H


def test_t_pose_facing_and_sides():
    J = standin_rest_joints()
    for j, name in enumerate(JOINT_NAMES):
        if name.startswith("left_"):
            assert J[j, 0] > 0.0, name
            mirror = JOINT_NAMES.index("right_" + name[5:])
            np.testing.assert_allclose(J[mirror], J[j] * (-1.0, 1.0, 1.0), atol=1e-15)
    arm = [LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST]
    np.testing.assert_allclose(J[arm, 1:], np.broadcast_to(J[LEFT_SHOULDER, 1:], (3, 2)))  # along +x
    assert np.all(np.diff(J[arm, 0]) > 0.0)
    left_fingers = J[25:40]
    assert np.all(left_fingers[:, 0] > J[LEFT_WRIST, 0])
    thumb = J[37:40]
    assert np.all(thumb[:, 2] > J[25:37, 2].max() - 1e-12)  # thumb forward of the fingers
    assert J[LEFT_EYE, 2] > J[HEAD, 2] and J[JAW, 2] > J[HEAD, 2]  # face forward (+z)
    assert all(PARENTS[j] < j for j in range(1, 55))


def test_shape_directions(arrays):
    v, S = arrays["v_template"], arrays["shapedirs"]
    floor = floor_height()

    def vertices(column, amount=1.0):
        return v + amount * S[:, :, column]

    tall = vertices(0)
    assert tall[:, 1].max() - floor == pytest.approx(1.05 * H)
    assert tall[:, 1].min() == pytest.approx(floor)  # feet stay on the floor
    model_joints = arrays["J_regressor"]
    J = standin_rest_joints()

    def joints(column, amount=1.0):
        return model_joints @ vertices(column, amount)

    wide = joints(1)
    assert wide[LEFT_SHOULDER, 0] - wide[RIGHT_SHOULDER, 0] == pytest.approx(1.05 * 0.259 * H)
    long_arm = joints(2)
    assert np.linalg.norm(long_arm[LEFT_ELBOW] - long_arm[LEFT_SHOULDER]) == pytest.approx(1.05 * 0.186 * H)
    np.testing.assert_allclose(long_arm[:LEFT_ELBOW], J[:LEFT_ELBOW], atol=1e-12)
    long_leg = joints(3)
    assert long_leg[LEFT_HIP, 1] - long_leg[LEFT_ANKLE, 1] == pytest.approx(1.05 * (0.530 - 0.039) * H)
    np.testing.assert_allclose(long_leg[HEAD], J[HEAD], atol=1e-12)
    assert np.all(S[:, :, 4:300] == 0.0) and np.all(S[:, :, 303:] == 0.0)


def test_expressions_move_only_the_head_region(arrays):
    S, weights = arrays["shapedirs"], arrays["weights"]
    head_region = [HEAD, JAW, LEFT_EYE, RIGHT_EYE]
    moved = np.flatnonzero(np.abs(S[:, :, 300:]).max(axis=(1, 2)) > 0.0)
    assert moved.size > 0
    assert set(np.flatnonzero(weights[moved].max(axis=0))) <= set(head_region)
    assert np.abs(S[:, :, 300:]).max() <= 0.002 + 1e-15


def test_write_and_load(tmp_path):
    path = write_standin_body_model(tmp_path / "sub" / "standin.npz")
    assert path.is_file() and sorted(p.name for p in path.parent.iterdir()) == ["standin.npz"]  # no temp left
    model = load_body_model(path)
    assert model.is_standin and model.num_vertices == build_standin_arrays()["v_template"].shape[0]
    expressions = np.zeros(100)
    expressions[:3] = 1.0
    shift = np.abs(rest_joints(model, np.zeros(300), expressions) - rest_joints(model, np.zeros(300))).max(axis=1)
    moved = np.flatnonzero(shift > 1e-12)
    assert set(moved) == {JAW, LEFT_EYE, RIGHT_EYE}
    with pytest.raises(ValueError, match=r"path: expected a file name ending in \.npz"):
        write_standin_body_model(tmp_path / "standin.pkl")


def test_config():
    short = StandinConfig(height=1.60)
    assert standing_trans(short)[1] == pytest.approx(0.560 * 1.60 + 0.35)
    np.testing.assert_allclose(standin_rest_joints(short)[PELVIS], (0.0, -0.35, 0.0))
    small = build_standin_arrays(StandinConfig(num_betas=10, num_expressions=2))
    assert small["shapedirs"].shape[2] == 12
    for bad in ({"version": 2}, {"height": 0.1}, {"num_betas": 3}):
        with pytest.raises(ValueError, match="StandinConfig"):
            StandinConfig(**bad)
