"""Loading the SMPL-X body model file (the four arrays that joint positions need) and rest joints.

``v_template``, ``shapedirs``, ``J_regressor`` and ``kintree_table`` are required (smplx.md §3): rest joints
need no skinning, pose blend shapes or faces.  The mesh's ``f`` (faces) and ``weights`` (skinning), when the
file has them (SMPL-X files and the stand-in do), are read too: the subject's segment masses are placed at the
volume centroids of its mesh (:mod:`beat2g1.smplx.balance`).  The licensed file (``SMPLX_NEUTRAL_2020.npz`` for
BEAT2) is brought by the user from https://smpl-x.is.tue.mpg.de (registration required) and never bundled; tests use
the stand-in of :mod:`beat2g1.smplx.standin`, written in the same format.

Rest joints (metres, Y-up model frame, facing +z, left +x):

    J(beta, psi) = J_regressor (v_template + S[:, :, :n_b] beta + S[:, :, num_betas:num_betas + n_e] psi)

with ``S = shapedirs``; in the SMPL-X 2020 layout the expression directions start at column ``num_betas =
300``.  Because ``J_regressor`` is linear this is evaluated as ``J_0 + D[:, :, :n_b] beta + ...`` with the
regressed template ``J_0 = J_regressor v_template`` (55, 3) and regressed directions ``D = J_regressor S``
(55, 3, K), computed once per model (lazily, cached), so each call is a (165 x 400) matrix-vector product.

Supported files:

* ``.npz`` (``np.load(..., allow_pickle=True)``; real SMPL-X npz files keep some object arrays, so only load
  files you trust -- a pickle can run code).
* ``.pkl`` (the SMPL-X pickle): read **without chumpy**.  A restricted unpickler allows numpy, scipy.sparse
  and a few builtins; ``chumpy.*`` classes map to a local stand-in that keeps the pickled state, from which
  the array is recovered (a plain ``chumpy.Ch`` keeps it under ``'x'``).  A sparse ``J_regressor`` is made
  dense.
"""

from __future__ import annotations

import functools
import os
import pickle
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse

from beat2g1.errors import InputFileError
from beat2g1.hashing import file_sha256
from beat2g1.smplx.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS

#: Keys read from the model file.
REQUIRED_KEYS: tuple[str, ...] = ("v_template", "shapedirs", "J_regressor", "kintree_table")
#: Optional mesh keys: faces ``(F, 3)`` and skinning weights ``(V, >= 55)``.
MESH_KEYS: tuple[str, ...] = ("f", "weights")
#: Extra key that marks the beat2g1 stand-in (see :mod:`beat2g1.smplx.standin`).
NOTICE_KEY = "notice"
#: A ``J_regressor`` row must sum to 1 within this (a joint is a weighted mean of vertices).
J_REGRESSOR_SUM_TOLERANCE = 1e-2
#: ... and no weight may be below this ("non-negative-ish").
J_REGRESSOR_MIN_WEIGHT = -1e-2
_OBTAIN = ("register at https://smpl-x.is.tue.mpg.de and download SMPLX_NEUTRAL_2020.npz (the BEAT2 model), "
           "or write a test stand-in with beat2g1.smplx.write_standin_body_model")


class BodyModelError(InputFileError):
    """The body model file is missing, unreadable or not an SMPL-X model; the message names the file,
    the key, what was wrong and the fix."""


@dataclass(frozen=True, eq=False)
class BodyModel:
    """The parts of an SMPL-X model file that joint positions need.

    Attributes:
        path: the file read.
        sha256: hex sha256 of the file bytes (recorded in dataset manifests).
        v_template: ``(V, 3)`` float64 template vertices, metres, Y-up model frame.
        shapedirs: ``(V, 3, K)`` float64 blend shapes; columns ``[0, num_betas)`` are shape,
            ``[num_betas, K)`` expressions.
        j_regressor: ``(55, V)`` float64 dense joint regressor (rows are convex-ish vertex weights).
        parents: ``(55,)`` int64 parent of each joint (``kintree_table[0]``, root forced to -1).
        num_betas: number of shape columns (300 for the SMPL-X 2020 files).
        num_expressions: number of expression columns used (100 for the SMPL-X 2020 files).
        description: the stand-in's notice text, or ``"SMPL-X model file <name>"``.
        is_standin: ``True`` for the beat2g1 stand-in (file has a ``notice`` key).
        faces: ``(F, 3)`` int64 mesh triangles (vertex indices), or ``None`` when the file has no ``f``.
        weights: ``(V, 55)`` float64 skinning weights of the skeleton joints (``weights[v, j]``: how much vertex
            ``v`` moves with joint ``j``), or ``None`` when the file has no ``weights``.
    """

    path: Path
    sha256: str
    v_template: np.ndarray
    shapedirs: np.ndarray
    j_regressor: np.ndarray
    parents: np.ndarray
    num_betas: int
    num_expressions: int
    description: str
    is_standin: bool
    faces: np.ndarray | None = None
    weights: np.ndarray | None = None

    @property
    def num_vertices(self) -> int:
        return self.v_template.shape[0]

    @functools.cached_property
    def joint_template(self) -> np.ndarray:
        """``(55, 3)`` regressed template joints ``J_regressor v_template`` (betas = 0), read-only."""
        return _readonly(self.j_regressor[:, self._support] @ self.v_template[self._support])

    @functools.cached_property
    def joint_shapedirs(self) -> np.ndarray:
        """``(55, 3, K)`` regressed blend shapes ``J_regressor shapedirs``, read-only."""
        support = self._support
        flat = self.shapedirs[support].reshape(support.size, -1)
        return _readonly((self.j_regressor[:, support] @ flat).reshape(NUM_JOINTS, 3, -1))

    @functools.cached_property
    def _support(self) -> np.ndarray:
        """Vertices with a non-zero regressor weight (a few hundred of 10,475 in SMPL-X)."""
        return np.flatnonzero(np.any(self.j_regressor != 0.0, axis=0))


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------- pickles


class _ChumpyStandin:
    """Replaces any ``chumpy`` class while unpickling: keeps the pickled state so the array can be recovered."""

    _chumpy_class = "chumpy.?"

    def __init__(self, *args, **kwargs):
        self.args, self.state = args, kwargs or None

    def __setstate__(self, state):
        self.state = state


@functools.cache
def _chumpy_class(module: str, name: str) -> type:
    return type(name, (_ChumpyStandin,), {"_chumpy_class": f"{module}.{name}"})


_BUILTINS = {"object", "set", "frozenset", "list", "dict", "tuple", "slice", "complex", "bytearray", "int",
             "float", "str", "bool", "long", "unicode"}  # py2 long/unicode are mapped to int/str by fix_imports


class _ModelUnpickler(pickle.Unpickler):
    """Unpickler for SMPL-X pickles: numpy, scipy.sparse, chumpy stand-ins and plain builtins only."""

    def __init__(self, handle, path: Path):
        super().__init__(handle, encoding="latin1")
        self._path = path

    def find_class(self, module: str, name: str):
        root = module.split(".")[0]
        if root == "chumpy":
            return _chumpy_class(module, name)
        if root == "numpy":
            if module.startswith("numpy.core") and hasattr(np, "_core"):  # numpy >= 2 renamed numpy.core
                module = "numpy._core" + module[len("numpy.core"):]
            return super().find_class(module, name)
        if module.startswith("scipy.sparse"):
            if hasattr(scipy.sparse, name):  # csc_matrix etc. live at the top level in every scipy version
                return getattr(scipy.sparse, name)
            return super().find_class(module, name)
        if ((module in ("copy_reg", "copyreg") and name == "_reconstructor")
                or (module in ("__builtin__", "builtins") and name in _BUILTINS)
                or (module == "_codecs" and name == "encode")):  # Python 3 protocol-2 pickles of bytes
            return super().find_class(module, name)
        raise BodyModelError(
            f"{self._path}: the pickle references {module}.{name}, which is neither numpy, scipy.sparse nor "
            f"chumpy; refusing to load it (a pickle can run code). Convert the model to .npz, or use the "
            f"official SMPLX_NEUTRAL_2020.npz"
        )


def _from_chumpy(value: _ChumpyStandin, path: Path, key: str) -> np.ndarray:
    state = value.state
    if isinstance(state, tuple) and len(state) == 2 and isinstance(state[0], dict):
        state = state[0]  # (dict, slotstate)
    if isinstance(state, Mapping):
        if isinstance(state.get("x"), np.ndarray):
            return state["x"]
        arrays = [v for v in state.values() if isinstance(v, np.ndarray)]
        if len(arrays) == 1:
            return arrays[0]
    raise BodyModelError(
        f"{path}: key {key!r} is a {value._chumpy_class} object whose value is not stored as a plain array "
        f"(a chumpy expression needs chumpy to evaluate); convert the model to .npz with chumpy installed "
        f"(np.array(value) for each key), or use the official SMPLX_NEUTRAL_2020.npz"
    )


def _read_pickle(path: Path) -> dict:
    try:
        with open(path, "rb") as handle:
            data = _ModelUnpickler(handle, path).load()
    except BodyModelError:
        raise
    except Exception as error:  # any unpickling failure means an unreadable file
        raise BodyModelError(f"{path}: cannot read the file as an SMPL-X pickle ({type(error).__name__}: "
                             f"{error}); {_OBTAIN}") from error
    if not isinstance(data, Mapping):
        raise BodyModelError(f"{path}: the pickle holds a {type(data).__name__}, expected a dict of model "
                             f"arrays; {_OBTAIN}")
    return dict(data)


# --------------------------------------------------------------------------------------------- loading


def _as_array(value: object, path: Path, key: str) -> np.ndarray:
    """Plain ndarray from an ndarray, a 0-d object array, a scipy sparse matrix or a chumpy stand-in."""
    if isinstance(value, np.ndarray) and value.dtype == object and value.shape == ():
        value = value.item()
    if isinstance(value, _ChumpyStandin):
        value = _from_chumpy(value, path, key)
    if scipy.sparse.issparse(value):
        value = value.toarray()
    try:
        array = np.asarray(value)
    except Exception as error:
        raise BodyModelError(f"{path}: key {key!r} holds a {type(value).__name__}, expected a numeric array; "
                             f"{_OBTAIN}") from error
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise BodyModelError(f"{path}: key {key!r} has dtype {array.dtype}, expected a numeric array; {_OBTAIN}")
    return array


def _read_npz(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=True) as npz:
            keys = set(npz.files)
            data = {key: npz[key] for key in (*REQUIRED_KEYS, *MESH_KEYS, NOTICE_KEY) if key in keys}
            data["__keys__"] = sorted(keys)
    except (OSError, ValueError, EOFError, ImportError, zipfile.BadZipFile, pickle.UnpicklingError) as error:
        raise BodyModelError(f"{path}: cannot read the file as an .npz archive ({type(error).__name__}: "
                             f"{error}); {_OBTAIN}") from error
    return data


def _float_array(data: Mapping, key: str, path: Path) -> np.ndarray:
    array = _as_array(data[key], path, key).astype(np.float64, copy=False)
    if not np.isfinite(array).all():
        raise BodyModelError(f"{path}: key {key!r} has {int((~np.isfinite(array)).sum())} NaN/inf values; "
                             f"the file is corrupt, {_OBTAIN}")
    return np.ascontiguousarray(array)


def load_body_model(
    path: str | os.PathLike[str],
    num_betas: int = 300,
    num_expressions: int = 100,
) -> BodyModel:
    """Read and check an SMPL-X model file (``.npz`` or ``.pkl``).

    Args:
        path: the model file, e.g. ``SMPLX_NEUTRAL_2020.npz`` (BEAT2 uses the neutral 2020 model).
        num_betas: shape columns of ``shapedirs`` (300 for BEAT2); expressions start at this column.
        num_expressions: expression columns (100 for BEAT2).

    Checks: the four keys exist; ``v_template`` is (V, 3), ``shapedirs`` (V, 3, K) with
    ``K >= num_betas + num_expressions`` (smplx silently falls back to a 10-beta layout when it is not, reading
    expressions from the wrong columns; we refuse), ``J_regressor`` (>= 55, V) -- files with more rows keep
    only the first 55, the skeleton joints --, ``kintree_table`` (2, >= 55) whose first row matches the SMPL-X
    parent array for the first 55 joints (the root entry, often the sentinel 4294967295, is ignored and set
    to -1); all values finite; every regressor row sums to 1 within :data:`J_REGRESSOR_SUM_TOLERANCE` with no
    weight below :data:`J_REGRESSOR_MIN_WEIGHT`.

    Raises:
        BodyModelError: the file is missing or unreadable, a key is missing, or a check fails; the message
            names the file and the key.
    """
    path = Path(path)
    if num_betas < 1 or num_expressions < 0:
        raise ValueError(f"num_betas/num_expressions: expected >= 1 and >= 0, got {num_betas}, {num_expressions}")
    if not path.is_file():
        raise BodyModelError(f"{path}: body model file not found; {_OBTAIN}, and pass its path")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        data = _read_npz(path)
    elif suffix == ".pkl":
        data = _read_pickle(path)
        data["__keys__"] = sorted(map(str, data))
    else:
        raise BodyModelError(f"{path}: unsupported file type {suffix!r}; expected an SMPL-X .npz or .pkl file")
    for key in REQUIRED_KEYS:
        if key not in data:
            raise BodyModelError(f"{path}: missing key {key!r} (keys present: {', '.join(data['__keys__'])}); "
                                 f"this is not an SMPL-X model file -- {_OBTAIN}")

    v_template = _float_array(data, "v_template", path)
    if v_template.ndim != 2 or v_template.shape[1] != 3 or v_template.shape[0] == 0:
        raise BodyModelError(f"{path}: key 'v_template' has shape {v_template.shape}, expected (V, 3)")
    vertices = v_template.shape[0]
    shapedirs = _float_array(data, "shapedirs", path)
    if shapedirs.ndim != 3 or shapedirs.shape[:2] != (vertices, 3):
        raise BodyModelError(f"{path}: key 'shapedirs' has shape {shapedirs.shape}, expected ({vertices}, 3, K) "
                             f"matching v_template")
    needed = num_betas + num_expressions
    if shapedirs.shape[2] < needed:
        raise BodyModelError(
            f"{path}: key 'shapedirs' has K = {shapedirs.shape[2]} columns, expected >= {needed} "
            f"({num_betas} betas + {num_expressions} expressions); smplx would silently switch to a 10-beta "
            f"layout and read expressions from the wrong columns. Use SMPLX_NEUTRAL_2020.npz (K = 400) or pass "
            f"the num_betas/num_expressions this file was built with"
        )
    j_regressor = _float_array(data, "J_regressor", path)
    if j_regressor.ndim != 2 or j_regressor.shape[0] < NUM_JOINTS or j_regressor.shape[1] != vertices:
        raise BodyModelError(f"{path}: key 'J_regressor' has shape {j_regressor.shape}, expected "
                             f"({NUM_JOINTS}, {vertices}) (joints x vertices)")
    j_regressor = np.ascontiguousarray(j_regressor[:NUM_JOINTS])
    parents = _parents(data, path)
    _check_regressor(j_regressor, path)

    faces, weights = _mesh(data, path, vertices)
    notice = data.get(NOTICE_KEY)
    description = str(np.asarray(notice).item()) if notice is not None else f"SMPL-X model file {path.name}"
    return BodyModel(
        path=path.resolve(), sha256=file_sha256(path), v_template=_readonly(v_template),
        shapedirs=_readonly(shapedirs), j_regressor=_readonly(j_regressor), parents=_readonly(parents),
        num_betas=int(num_betas), num_expressions=int(num_expressions), description=description,
        is_standin=notice is not None, faces=faces, weights=weights,
    )


def _mesh(data: Mapping, path: Path, vertices: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The optional faces and skinning weights (:data:`MESH_KEYS`), checked; ``None`` for a key the file lacks.
    Weights with more than 55 columns keep the first 55 (the skeleton joints), like ``J_regressor``'s rows."""
    faces = weights = None
    if "f" in data:
        faces = _as_array(data["f"], path, "f")
        if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
            raise BodyModelError(f"{path}: key 'f' has shape {faces.shape} and dtype {faces.dtype}, expected "
                                 f"(F, 3) integer vertex indices")
        faces = faces.astype(np.int64)
        if faces.size and (faces.min() < 0 or faces.max() >= vertices):
            raise BodyModelError(f"{path}: key 'f' indexes vertices {faces.min()}..{faces.max()}, expected "
                                 f"0..{vertices - 1}")
        faces = _readonly(np.ascontiguousarray(faces))
    if "weights" in data:
        weights = _float_array(data, "weights", path)
        if weights.ndim != 2 or weights.shape[0] != vertices or weights.shape[1] < NUM_JOINTS:
            raise BodyModelError(f"{path}: key 'weights' has shape {weights.shape}, expected ({vertices}, "
                                 f"{NUM_JOINTS}) (vertices x joints)")
        weights = _readonly(np.ascontiguousarray(weights[:, :NUM_JOINTS]))
    return faces, weights


def _parents(data: Mapping, path: Path) -> np.ndarray:
    table = _as_array(data["kintree_table"], path, "kintree_table")
    if table.ndim != 2 or table.shape[0] != 2 or table.shape[1] < NUM_JOINTS:
        raise BodyModelError(f"{path}: key 'kintree_table' has shape {table.shape}, expected (2, {NUM_JOINTS})")
    if not np.issubdtype(table.dtype, np.integer):
        if not np.array_equal(table, np.round(table)):
            raise BodyModelError(f"{path}: key 'kintree_table' holds non-integer values (dtype {table.dtype})")
    parents = table[0, :NUM_JOINTS].astype(np.int64)
    parents[0] = -1  # as smplx does: the stored root entry is often a sentinel (4294967295)
    mismatch = np.flatnonzero(parents != PARENTS)
    if mismatch.size:
        j = int(mismatch[0])
        raise BodyModelError(
            f"{path}: key 'kintree_table' gives joint {j} ({JOINT_NAMES[j]}) the parent {int(parents[j])}, "
            f"expected {int(PARENTS[j])} ({JOINT_NAMES[PARENTS[j]]}); {mismatch.size} joints differ. This is not "
            f"an SMPL-X (55-joint) model -- SMPL/SMPL-H files have other trees; {_OBTAIN}"
        )
    return parents


def _check_regressor(j_regressor: np.ndarray, path: Path) -> None:
    sums = j_regressor.sum(axis=1)
    empty = np.flatnonzero(np.abs(sums) < 1e-12)
    if empty.size:
        j = int(empty[0])
        raise BodyModelError(f"{path}: key 'J_regressor' row {j} ({JOINT_NAMES[j]}) sums to 0, so that joint "
                             f"is regressed from no vertices; the file is not a usable SMPL-X model")
    off = np.flatnonzero(np.abs(sums - 1.0) > J_REGRESSOR_SUM_TOLERANCE)
    if off.size:
        j = int(off[0])
        raise BodyModelError(f"{path}: key 'J_regressor' row {j} ({JOINT_NAMES[j]}) sums to {sums[j]:.6g}, "
                             f"expected 1 +- {J_REGRESSOR_SUM_TOLERANCE} (a joint is a weighted mean of vertices)")
    low = j_regressor.min(axis=1)
    negative = np.flatnonzero(low < J_REGRESSOR_MIN_WEIGHT)
    if negative.size:
        j = int(negative[0])
        raise BodyModelError(f"{path}: key 'J_regressor' row {j} ({JOINT_NAMES[j]}) has weight {low[j]:.6g}, "
                             f"expected weights >= {J_REGRESSOR_MIN_WEIGHT}")


# --------------------------------------------------------------------------------------------- rest joints


def _coefficients(name: str, value: object, limit: int) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array of at most {limit} coefficients, got shape {array.shape}")
    if array.size > limit:
        raise ValueError(f"{name}: got {array.size} coefficients but the model has {limit}; pass at most {limit} "
                         f"(load_body_model(num_betas=..., num_expressions=...) sets the layout)")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: {int((~np.isfinite(array)).sum())} NaN/inf values")
    return array


def rest_joints(model: BodyModel, betas: np.ndarray, expressions: np.ndarray | None = None) -> np.ndarray:
    """``(55, 3)`` float64 rest (T-pose) joints in metres, Y-up model frame, for one set of coefficients.

    ``J = J_regressor (v_template + S[:, :, :n_b] betas + S[:, :, num_betas:num_betas + n_e] expressions)``,
    evaluated with the cached regressed template and directions (module docstring).

    Args:
        model: from :func:`load_body_model`.
        betas: ``(n_b,)`` shape coefficients, ``n_b <= model.num_betas`` (shorter is zero-padded; BEAT2 stores
            300 as float32).
        expressions: ``(n_e,)`` expression coefficients, ``n_e <= model.num_expressions``, or ``None`` for
            betas only.  Expressions move the jaw/head-region joints slightly; record which choice was made.

    Raises:
        ValueError: a coefficient array that is not 1-D, too long, or not finite (the message names it).
    """
    betas = _coefficients("betas", betas, model.num_betas)
    directions = model.joint_shapedirs
    joints = model.joint_template + directions[:, :, :betas.size] @ betas
    if expressions is not None:
        expressions = _coefficients("expressions", expressions, model.num_expressions)
        start = model.num_betas
        joints += directions[:, :, start:start + expressions.size] @ expressions
    return joints
