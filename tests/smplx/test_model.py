"""load_body_model (npz and chumpy-free pkl), its checks, and rest_joints."""

from __future__ import annotations

import copyreg
import datetime
import hashlib
import pickle
import sys
import types

import numpy as np
import pytest
import scipy.sparse

from beat2g1.smplx import (
    NOTICE,
    PARENTS,
    BodyModelError,
    build_standin_arrays,
    load_body_model,
    rest_joints,
    standin_rest_joints,
    write_standin_body_model,
)


@pytest.fixture(scope="module")
def arrays():
    return build_standin_arrays()


@pytest.fixture(scope="module")
def standin_path(tmp_path_factory):
    return write_standin_body_model(tmp_path_factory.mktemp("model") / "standin.npz")


@pytest.fixture(scope="module")
def model(standin_path):
    return load_body_model(standin_path)


def write_npz(path, arrays, **changes):
    data = {**arrays, **changes}
    np.savez(path, **{k: v for k, v in data.items() if v is not None})
    return path


# ------------------------------------------------------------------------------------------------ npz


def test_npz_round_trip(model, arrays, standin_path):
    np.testing.assert_array_equal(model.v_template, arrays["v_template"])
    np.testing.assert_array_equal(model.shapedirs, arrays["shapedirs"])
    np.testing.assert_array_equal(model.j_regressor, arrays["J_regressor"])
    np.testing.assert_array_equal(model.parents, PARENTS)
    assert model.parents.dtype == np.int64 and model.parents[0] == -1
    assert (model.num_betas, model.num_expressions) == (300, 100)
    assert model.is_standin and model.description == NOTICE
    assert model.sha256 == hashlib.sha256(standin_path.read_bytes()).hexdigest()
    assert model.path == standin_path.resolve()
    for array in (model.v_template, model.shapedirs, model.j_regressor, model.parents):
        assert array.dtype.kind in "fi" and not array.flags.writeable


def test_real_file_description(tmp_path, arrays):
    path = write_npz(tmp_path / "SMPLX_NEUTRAL_2020.npz", arrays, notice=None)
    model = load_body_model(path)
    assert not model.is_standin and model.description == "SMPL-X model file SMPLX_NEUTRAL_2020.npz"


def test_extra_regressor_rows_are_dropped(tmp_path, arrays):
    extra = np.vstack([arrays["J_regressor"], arrays["J_regressor"][:3]])
    kintree = np.hstack([arrays["kintree_table"], [[20, 20, 21], [55, 56, 57]]])
    model = load_body_model(write_npz(tmp_path / "m.npz", arrays, J_regressor=extra, kintree_table=kintree))
    assert model.j_regressor.shape == (55, arrays["v_template"].shape[0])


# ------------------------------------------------------------------------------------------------ pkl


class Ch:
    """Pickles like a plain ``chumpy.ch.Ch``: state dict with the value under 'x' (and chumpy bookkeeping)."""

    __module__, __qualname__ = "chumpy.ch", "Ch"  # what the pickle records; chumpy itself is not installed

    def __init__(self, x):
        self.x = x

    def __reduce_ex__(self, protocol):
        state = {"x": self.x, "_dirty_vars": set(), "_itr": None, "_depends_on_deps": {}, "_make_dense": False,
                 "_make_sparse": False}
        return copyreg.__newobj__, (type(self),), state


class ChExpression(Ch):
    """Like a chumpy operator node: no array of its own."""

    __module__, __qualname__ = "chumpy.ch_ops", "multiply"

    def __reduce_ex__(self, protocol):
        return copyreg.__newobj__, (type(self),), {"a": Ch(self.x), "b": 2.0, "_dirty_vars": set()}


def chumpy_pickle(payload, monkeypatch) -> bytes:
    """Pickle ``payload`` so that it references ``chumpy.ch.Ch``/``chumpy.ch_ops.multiply`` (chumpy is absent)."""
    with monkeypatch.context() as patch:
        chumpy, ch, ops = (types.ModuleType(name) for name in ("chumpy", "chumpy.ch", "chumpy.ch_ops"))
        ch.Ch, ops.multiply = Ch, ChExpression
        for name, module in (("chumpy", chumpy), ("chumpy.ch", ch), ("chumpy.ch_ops", ops)):
            patch.setitem(sys.modules, name, module)
        data = pickle.dumps(payload, protocol=2)
    assert "chumpy" not in sys.modules
    assert b"chumpy.ch" in data
    return data


def test_pkl_with_chumpy_and_sparse_loads_identically(tmp_path, arrays, model, monkeypatch):
    payload = {k: v for k, v in arrays.items() if k != "notice"}
    payload["shapedirs"] = Ch(arrays["shapedirs"])
    payload["v_template"] = Ch(arrays["v_template"])
    payload["J_regressor"] = scipy.sparse.csc_matrix(arrays["J_regressor"])
    payload["bs_style"] = "lbs"
    path = tmp_path / "SMPLX_NEUTRAL.pkl"
    path.write_bytes(chumpy_pickle(payload, monkeypatch))
    loaded = load_body_model(path)
    for name in ("v_template", "shapedirs", "j_regressor", "parents"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name))
    assert loaded.j_regressor.flags.c_contiguous and isinstance(loaded.j_regressor, np.ndarray)
    assert not loaded.is_standin and loaded.description == "SMPL-X model file SMPLX_NEUTRAL.pkl"
    np.testing.assert_allclose(rest_joints(loaded, np.ones(300)), rest_joints(model, np.ones(300)), atol=1e-12)


def test_pkl_chumpy_expression_is_refused(tmp_path, arrays, monkeypatch):
    payload = {**arrays, "shapedirs": ChExpression(arrays["shapedirs"])}
    path = tmp_path / "expr.pkl"
    path.write_bytes(chumpy_pickle(payload, monkeypatch))
    with pytest.raises(BodyModelError, match=r"expr\.pkl.*'shapedirs'.*chumpy\.ch_ops\.multiply"):
        load_body_model(path)


def test_pkl_with_other_classes_is_refused(tmp_path, arrays):
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({**arrays, "when": datetime.date(2020, 1, 1)}))
    with pytest.raises(BodyModelError, match=r"evil\.pkl.*datetime\.date.*refusing"):
        load_body_model(path)


def test_pkl_not_a_dict(tmp_path):
    path = tmp_path / "list.pkl"
    path.write_bytes(pickle.dumps([1, 2, 3]))
    with pytest.raises(BodyModelError, match=r"list\.pkl.*list"):
        load_body_model(path)


# ------------------------------------------------------------------------------------------------ errors


@pytest.mark.parametrize("key", ["v_template", "shapedirs", "J_regressor", "kintree_table"])
def test_missing_key(tmp_path, arrays, key):
    path = write_npz(tmp_path / "m.npz", arrays, **{key: None})
    with pytest.raises(BodyModelError, match=rf"m\.npz: missing key '{key}'"):
        load_body_model(path)


def test_wrong_kintree_table(tmp_path, arrays):
    kintree = arrays["kintree_table"].copy()
    kintree[0, 18] = 15
    with pytest.raises(BodyModelError, match=r"'kintree_table'.*joint 18 \(left_elbow\).*parent 15.*expected 16"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, kintree_table=kintree))
    with pytest.raises(BodyModelError, match=r"'kintree_table' has shape \(2, 52\)"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, kintree_table=kintree[:, :52]))


def test_root_sentinel_is_ignored(tmp_path, arrays):
    for root in (4294967295, -1, 0):
        kintree = arrays["kintree_table"].copy()
        kintree[0, 0] = root
        assert load_body_model(write_npz(tmp_path / "m.npz", arrays, kintree_table=kintree)).parents[0] == -1


def test_too_few_shape_columns(tmp_path, arrays):
    path = write_npz(tmp_path / "m.npz", arrays, shapedirs=arrays["shapedirs"][:, :, :310])
    with pytest.raises(BodyModelError, match=r"'shapedirs' has K = 310 columns, expected >= 400.*10-beta"):
        load_body_model(path)
    model = load_body_model(path, num_betas=300, num_expressions=10)  # explicit layout: accepted
    assert model.num_expressions == 10


@pytest.mark.parametrize(("key", "make", "pattern"), [
    ("v_template", lambda a: a["v_template"][:, :2], r"'v_template' has shape \(1080, 2\), expected \(V, 3\)"),
    ("shapedirs", lambda a: a["shapedirs"][:-1], r"'shapedirs' has shape \(1079, 3, 400\), expected \(1080, 3, K\)"),
    ("shapedirs", lambda a: a["shapedirs"][:, :, 0], r"'shapedirs' has shape \(1080, 3\)"),
    ("J_regressor", lambda a: a["J_regressor"][:54], r"'J_regressor' has shape \(54, 1080\), expected \(55, 1080\)"),
    ("J_regressor", lambda a: a["J_regressor"][:, :-1], r"'J_regressor' has shape \(55, 1079\)"),
])
def test_wrong_shapes(tmp_path, arrays, key, make, pattern):
    with pytest.raises(BodyModelError, match=r"m\.npz: key " + pattern):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, **{key: make(arrays)}))


def test_bad_values(tmp_path, arrays):
    v = arrays["v_template"].copy()
    v[3, 1] = np.nan
    with pytest.raises(BodyModelError, match=r"'v_template' has 1 NaN/inf"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, v_template=v))
    j = arrays["J_regressor"].copy()
    j[22] = 0.0
    with pytest.raises(BodyModelError, match=r"'J_regressor' row 22 \(jaw\) sums to 0"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, J_regressor=j))
    j[22] = 2.0 * arrays["J_regressor"][22]
    with pytest.raises(BodyModelError, match=r"row 22 \(jaw\) sums to 2"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, J_regressor=j))
    j[22] = arrays["J_regressor"][22] * 1.5
    j[22, 0] = -0.5
    with pytest.raises(BodyModelError, match=r"row 22 \(jaw\) has weight -0.5"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, J_regressor=j))
    with pytest.raises(BodyModelError, match=r"'v_template' has dtype <U"):
        load_body_model(write_npz(tmp_path / "m.npz", arrays, v_template=np.array(["a", "b"])))


def test_unreadable_files(tmp_path, standin_path):
    with pytest.raises(BodyModelError, match=r"nope\.npz: body model file not found.*smpl-x\.is\.tue\.mpg\.de"):
        load_body_model(tmp_path / "nope.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip archive" * 10)
    with pytest.raises(BodyModelError, match=r"garbage\.npz: cannot read the file as an \.npz"):
        load_body_model(garbage)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(standin_path.read_bytes()[:5000])
    with pytest.raises(BodyModelError, match=r"truncated\.npz: cannot read"):
        load_body_model(truncated)
    broken = tmp_path / "broken.pkl"
    broken.write_bytes(pickle.dumps({"a": 1})[:-3])
    with pytest.raises(BodyModelError, match=r"broken\.pkl: cannot read the file as an SMPL-X pickle"):
        load_body_model(broken)
    other = tmp_path / "model.json"
    other.write_text("{}")
    with pytest.raises(BodyModelError, match=r"model\.json: unsupported file type '\.json'"):
        load_body_model(other)
    assert issubclass(BodyModelError, ValueError)


# ------------------------------------------------------------------------------------------------ rest joints


def test_rest_joints_betas_zero_is_the_standin_skeleton(model):
    np.testing.assert_allclose(rest_joints(model, np.zeros(300)), standin_rest_joints(), atol=1e-12)
    np.testing.assert_allclose(rest_joints(model, np.zeros(0)), standin_rest_joints(), atol=1e-12)


def test_rest_joints_matches_the_vertex_formula(model):
    rng = np.random.default_rng(3)
    betas, expressions = rng.normal(size=300), rng.normal(size=100)
    coefficients = np.concatenate([betas, expressions])
    direct = model.j_regressor @ (model.v_template + model.shapedirs @ coefficients)
    np.testing.assert_allclose(rest_joints(model, betas, expressions), direct, atol=1e-12)
    # Short inputs are zero-padded; float32 (as BEAT2 stores betas) is accepted.
    short = rest_joints(model, betas[:10].astype(np.float32), expressions[:5])
    padded = np.concatenate([betas[:10].astype(np.float32), np.zeros(290), expressions[:5], np.zeros(95)])
    np.testing.assert_allclose(short, model.j_regressor @ (model.v_template + model.shapedirs @ padded), atol=1e-12)


def test_rest_joints_uses_cached_regressed_directions(model):
    assert model.joint_shapedirs is model.joint_shapedirs
    assert model.joint_shapedirs.shape == (55, 3, 400) and model.joint_template.shape == (55, 3)


def test_expression_columns_follow_num_betas(standin_path):
    model = load_body_model(standin_path, num_betas=10, num_expressions=10)
    expressions = np.zeros(10)
    expressions[0] = 1.0  # column 10: zero in the stand-in (its jaw direction is column 300)
    np.testing.assert_allclose(rest_joints(model, np.zeros(10), expressions), standin_rest_joints(), atol=1e-12)


def test_rest_joints_bad_inputs(model):
    with pytest.raises(ValueError, match=r"betas: got 301 coefficients but the model has 300"):
        rest_joints(model, np.zeros(301))
    with pytest.raises(ValueError, match=r"expressions: got 101 coefficients"):
        rest_joints(model, np.zeros(300), np.zeros(101))
    with pytest.raises(ValueError, match=r"betas: expected a 1-D array"):
        rest_joints(model, np.zeros((1, 300)))
    with pytest.raises(ValueError, match=r"expressions: 1 NaN/inf"):
        rest_joints(model, np.zeros(3), np.array([0.0, np.nan]))
