"""SMPL-X parameter files that are not BEAT2 takes, read into BEAT2's conventions.

:func:`load_params` returns a :class:`~beat2g1.beat2.Beat2Motion` in BEAT2's world and dtypes (Y up; ``poses``
``(T, 165)`` float32, 55 joints x axis-angle; ``trans`` float64 m; ``betas`` float32, at least 10; ``expressions``
zeros ``(T, 100)`` float64, or the file's own for a BEAT2 file; 30 fps) and a :class:`MotionSource` recording
what was read and what was assumed.

=============  ===========================================  ===========  ===============================  =============
format         detected by                                  up axis      frame rate                       joint layout
=============  ===========================================  ===========  ===============================  =============
``phuma-npy``  ``.npy``, one ``(T, 69)`` float array:       Y (PHUMA)    30 fps (PHUMA's convention)      body-22
               ``[0:3]`` transl, ``[3:6]`` global_orient,                unless ``fps=`` is given
               ``[6:69]`` body_pose; no betas
``amass-npz``  ``.npz`` with ``poses`` and ``trans``        Z (AMASS)    ``mocap_framerate`` or           smplh-52
               (``betas`` optional, any length)                          ``mocap_frame_rate``; else       (T, 156) or
                                                                         ``fps=`` is required             smplx-55
                                                                                                          (T, 165)
``beat2-npz``  ``.npz`` with ``expressions`` and ``model``  Y (BEAT2)    ``mocap_frame_rate``             smplx-55
               (BEAT2's key set, read by ``load_motion``)
``smplx-npz``  ``.npz`` with ``transl``, ``global_orient``  ``up_axis=`` a rate key if present, else       by the keys
               and ``body_pose`` (the ``smplx`` package's   required     ``fps=`` is required             present
               layout; optional ``betas``, ``*_hand_pose``,
               ``jaw_pose``, ``leye_pose``, ``reye_pose``)
=============  ===========================================  ===========  ===============================  =============

Flags.  ``up_axis=`` is used only where the file cannot tell (``smplx-npz``); a flag that contradicts a format's
own up axis is an error (it is a mistake, e.g. a flag meant for other files of a folder).  ``fps=`` replaces
PHUMA's 30 fps convention and fills in a missing rate key; one that contradicts a rate stored in the file is an
error.  :class:`MotionSource` says how each was known.

Joint layouts.  SMPL-X's 55 joints are the 22 body joints, jaw, two eyes, then 15 + 15 hand joints; SMPL-H's 52
are the same 22 body joints followed directly by the hands, so an SMPL-H ``poses`` row maps to SMPL-X columns
``[0:66] <- [0:66]`` and ``[75:165] <- [66:156]`` with jaw and eyes zero.  Missing groups (jaw, eyes, hands) are
zero rotations and listed in :attr:`MotionSource.zeroed` (the G1 has no fingers, jaw or eyes).  Missing betas
are the neutral shape (zeros), recorded as assumed; fewer than 10 are zero-padded to 10.  SMPL-H betas (AMASS)
are used as SMPL-X coefficients, an approximation the record's ``joint_layout`` makes visible.

Z-up -> Y-up, exactly.  ``global_orient`` pivots about the rest pelvis joint ``J0(betas)`` (smplx.md §5), so
with ``R`` = :data:`~beat2g1.smplx.Y_UP_TO_Z_UP` a Z-up file becomes

    global_orient' = R^T R_go        trans' = R^T (trans + J0) - J0

which gives pelvis ``J0 + trans' = R^T (J0 + trans)`` and every joint rotated by ``R^T`` about the world origin.
``J0`` comes from the body model (:func:`~beat2g1.smplx.rest_joints` of the betas the motion carries), so reading
a Z-up file needs ``body_model=``.

Resampling to 30 fps.  Output frame ``k`` is at time ``k / 30`` s, for every ``k`` with ``k / 30 <= (T - 1) / f``
(the source's last sample).  Source position ``u = k f / 30``, ``i = floor(u)``, ``w = u - i`` (``u`` within 1e-6
of a whole number counts as one, and that source frame is copied bit for bit); rotations are slerped per joint,
``q = q_i exp(w log(q_i^-1 q_i+1))`` (the shortest arc; scipy ``Rotation``, all frames and joints at once), and
``trans`` (and BEAT2 expressions) are interpolated linearly.  At the native rate nothing is touched.
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.beat2 import Beat2Motion, load_motion
from beat2g1.beat2.motion import MIN_BETAS, MOTION_FPS, NUM_EXPRESSIONS, NUM_SMPLX_JOINTS
from beat2g1.errors import FieldError
from beat2g1.resampling import resampling_grid, slerp
from beat2g1.smplx.kinematics import Y_UP_TO_Z_UP
from beat2g1.smplx.model import BodyModel, rest_joints

#: Version of the loading conventions (layouts, conversion, resampling); part of every cache key built on them.
PARAMS_VERSION = 1
FORMATS = ("phuma-npy", "amass-npz", "beat2-npz", "smplx-npz")
UP_AXES = ("y", "z")
SUFFIXES = (".npy", ".npz")
#: PHUMA's frame rate; its ``.npy`` files do not store one.
PHUMA_FPS = 30.0
PHUMA_WIDTH = 69
#: Speaker of a file that lies directly in the folder given (or is given itself).
DEFAULT_SPEAKER = "motions"
RATE_KEYS = ("mocap_framerate", "mocap_frame_rate", "fps")
POSE_WIDTH = 3 * NUM_SMPLX_JOINTS
_SMPLH_WIDTH = 156
_READ_ERRORS = (zipfile.BadZipFile, EOFError, ValueError, OSError, zlib.error)
_EXPORT = ("re-export the motion as .npz with poses (T, 156 or 165) + trans (T, 3) [+ betas, mocap_framerate] "
           "(AMASS) or transl + global_orient + body_pose [+ betas, hand/jaw/eye poses] (the smplx package)")
# smplx-npz keys of the joints beyond the body: (key, first SMPL-X column, width, group).
_EXTRA_POSES = (("jaw_pose", 66, 3, "jaw"), ("leye_pose", 69, 3, "eyes"), ("reye_pose", 72, 3, "eyes"),
                ("left_hand_pose", 75, 45, "hands"), ("right_hand_pose", 120, 45, "hands"))


class ParamsFileError(FieldError):
    """An SMPL-X parameter file that fits none of the supported layouts: unknown suffix or key set, a pickled
    object, a missing key, a wrong shape or dtype, arrays that disagree on T, or fewer than 2 frames.  An input
    file error of the toolkit's family (:class:`beat2g1.errors.FieldError`), not a BEAT2 one: a BEAT2-layout file
    read through :func:`load_params` fails with :func:`beat2g1.beat2.load_motion`'s own errors."""


class ParamsRateError(ParamsFileError):
    """A stored frame rate or an ``fps`` flag that is not a positive number."""


class NonFiniteParamsError(ParamsFileError):
    """NaN/inf in the poses, translation or betas; the problem names the fields and the first bad frame."""


class ConventionError(ParamsFileError):
    """The up axis or frame rate cannot be told from the file and no flag gives it, a flag contradicts the
    file, or a Z-up file was read without the body model its exact conversion needs."""


@dataclass(frozen=True)
class MotionSource:
    """What :func:`load_params` read and what it assumed (written into a clip's JSON by :meth:`to_dict`).

    Attributes:
        path: the file, as given.
        sha256: hex sha256 of the file's bytes.
        format: one of :data:`FORMATS`.
        up_axis: the file's up axis, ``"y"`` or ``"z"`` (the motion returned is always Y-up).
        up_axis_from: ``"file format"`` (PHUMA/BEAT2 Y-up, AMASS Z-up) or ``"flag"`` (``up_axis=``).
        source_fps: the file's frame rate (frames per second).
        fps_from: ``"file"`` (a rate key of the file), ``"file format"`` (PHUMA's 30 fps) or ``"flag"``.
        joint_layout: ``"smplx-55"``, ``"smplh-52"`` or ``"body-22"``: which joints the file holds.
        zeroed: joint groups the file lacks, set to zero rotation (``"jaw"``, ``"eyes"``, ``"hands"``).
        betas_from: ``"file"`` or ``"neutral (missing)"``.
        num_betas: shape coefficients in the file (0 when missing; the motion carries at least 10).
        source_frames: frames in the file.
        frames: frames after resampling to :attr:`fps`.
        fps: frame rate of the motion returned (30).
        version: :data:`PARAMS_VERSION`.
    """

    path: str
    sha256: str
    format: str
    up_axis: str
    up_axis_from: str
    source_fps: float
    fps_from: str
    joint_layout: str
    zeroed: tuple[str, ...]
    betas_from: str
    num_betas: int
    source_frames: int
    frames: int
    fps: int = MOTION_FPS
    version: int = PARAMS_VERSION

    @property
    def resampled(self) -> bool:
        """True when the source rate differs from :attr:`fps`."""
        return self.source_fps != self.fps

    def to_dict(self) -> dict:
        """Plain JSON types (``zeroed`` as a list)."""
        return asdict(self) | {"zeroed": list(self.zeroed)}


# --- the raw layouts -------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Raw:
    """A file's parameters in the SMPL-X 55-joint layout, at the file's rate and in its world."""

    poses: np.ndarray  # (T, 165) float64
    trans: np.ndarray  # (T, 3) float64
    betas: np.ndarray | None  # (B,) or None
    format: str
    up_axis: str | None  # None: the format cannot tell
    fps: float | None  # a rate stored in the file (None: none stored)
    fps_key: str | None
    layout: str
    zeroed: tuple[str, ...]
    gender: str


def _check_finite(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Raise naming every field with NaN/inf and the first bad frame over all of them."""
    bad = {key: ~np.isfinite(value).reshape(len(value), -1).all(axis=1) for key, value in arrays.items()}
    frames = np.flatnonzero(np.logical_or.reduce(list(bad.values())))
    if frames.size:
        keys = ", ".join(key for key, mask in bad.items() if mask.any())
        total = len(next(iter(arrays.values())))
        raise NonFiniteParamsError(path, keys, f"NaN/inf values in {frames.size} of {total} frames (first bad frame "
                                   f"{int(frames[0])})", "re-export the motion, or cut the bad frames out of the file")


def _array(path: Path, archive: Mapping, key: str) -> np.ndarray:
    try:
        return np.asarray(archive[key])
    except _READ_ERRORS as error:
        raise ParamsFileError(path, key, f"cannot be read ({type(error).__name__}: {error}); the file is truncated, "
                              "corrupt or holds a pickled object (never unpickled)", _EXPORT) from error


def _floats(path: Path, key: str, value: np.ndarray, widths: tuple[int, ...], frames: int | None) -> np.ndarray:
    """``value`` as ``(T, w)`` float64 for one ``w`` of ``widths`` ((T, w/3, 3) accepted), T == ``frames``."""
    shapes = " or ".join(f"(T, {w})" for w in widths)
    if value.dtype.kind != "f":
        raise ParamsFileError(path, key, f"expected floating-point values, got dtype {value.dtype}", _EXPORT)
    if value.ndim == 3 and value.shape[2] == 3 and 3 * value.shape[1] in widths:
        value = value.reshape(value.shape[0], -1)
    if value.ndim != 2 or value.shape[1] not in widths:
        raise ParamsFileError(path, key, f"expected shape {shapes}, got {value.shape}", _EXPORT)
    if frames is not None and value.shape[0] != frames:
        raise ParamsFileError(path, key, f"has {value.shape[0]} frames but the other arrays have {frames}", _EXPORT)
    return np.asarray(value, dtype=np.float64)


def _betas(path: Path, archive: Mapping, key: str = "betas") -> np.ndarray | None:
    if key not in archive:
        return None
    betas = _array(path, archive, key)
    if betas.ndim == 2 and betas.shape[0] == 1:
        betas = betas[0]
    if betas.dtype.kind != "f" or betas.ndim != 1:
        raise ParamsFileError(path, key, f"expected one float vector (B,) or (1, B) of shape coefficients, got dtype "
                              f"{betas.dtype} shape {betas.shape} (per-frame betas are not supported)", _EXPORT)
    return np.asarray(betas, dtype=np.float64)


def _rate(path: Path, archive: Mapping) -> tuple[float | None, str | None]:
    for key in RATE_KEYS:
        if key in archive:
            value = _array(path, archive, key)
            if value.size != 1 or value.dtype.kind not in "iuf":
                raise ParamsRateError(path, key, f"expected a single number of frames per second, got dtype "
                                      f"{value.dtype} shape {value.shape}", "store the rate as a number, e.g. 120.0")
            fps = float(value.reshape(()))
            if not (np.isfinite(fps) and fps > 0):
                raise ParamsRateError(path, key, f"is {fps:g}; expected a positive number of frames per second",
                                      "fix the rate key, or delete it and pass the rate with fps=/--fps")
            return fps, key
    return None, None


def _gender(archive: Mapping) -> str:
    try:
        value = np.asarray(archive["gender"]) if "gender" in archive else None
    except _READ_ERRORS:
        return "neutral"
    if value is None or value.ndim != 0 or value.dtype.kind not in "US":
        return "neutral"
    item = value[()]
    return (item.decode("ascii", errors="replace") if isinstance(item, bytes) else str(item)) or "neutral"


def _phuma(path: Path, data: np.ndarray) -> _Raw:
    if data.ndim != 2 or data.shape[1] != PHUMA_WIDTH or data.dtype.kind != "f":
        raise ParamsFileError(path, "array", f"expected PHUMA's (T, {PHUMA_WIDTH}) float layout (transl, "
                              f"global_orient, 21 body joints), got dtype {data.dtype} shape {data.shape}", _EXPORT)
    data = np.asarray(data, dtype=np.float64)
    _check_finite(path, {"transl (columns 0:3)": data[:, 0:3], "global_orient (columns 3:6)": data[:, 3:6],
                         "body_pose (columns 6:69)": data[:, 6:69]})
    poses = np.zeros((data.shape[0], POSE_WIDTH))
    poses[:, :66] = data[:, 3:69]
    return _Raw(poses, data[:, 0:3].copy(), None, "phuma-npy", "y", None, None, "body-22",
                ("jaw", "eyes", "hands"), "neutral")


def _amass(path: Path, archive: Mapping) -> _Raw:
    poses = _floats(path, "poses", _array(path, archive, "poses"), (_SMPLH_WIDTH, POSE_WIDTH), None)
    trans = _floats(path, "trans", _array(path, archive, "trans"), (3,), poses.shape[0])
    _check_finite(path, {"poses": poses, "trans": trans})
    if poses.shape[1] == _SMPLH_WIDTH:
        smplx = np.zeros((poses.shape[0], POSE_WIDTH))
        smplx[:, :66], smplx[:, 75:] = poses[:, :66], poses[:, 66:]
        poses, layout, zeroed = smplx, "smplh-52", ("jaw", "eyes")
    else:
        layout, zeroed = "smplx-55", ()
    fps, key = _rate(path, archive)
    return _Raw(poses, trans, _betas(path, archive), "amass-npz", "z", fps, key, layout, zeroed, _gender(archive))


def _smplx_layout(path: Path, archive: Mapping) -> _Raw:
    orient = _floats(path, "global_orient", _array(path, archive, "global_orient"), (3,), None)
    frames = orient.shape[0]
    poses = np.zeros((frames, POSE_WIDTH))
    poses[:, 0:3] = orient
    poses[:, 3:66] = _floats(path, "body_pose", _array(path, archive, "body_pose"), (63,), frames)
    trans = _floats(path, "transl", _array(path, archive, "transl"), (3,), frames)
    arrays = {"global_orient": orient, "body_pose": poses[:, 3:66], "transl": trans}
    present = set()
    for key, start, width, group in _EXTRA_POSES:
        if key in archive:
            value = _array(path, archive, key)
            if key.endswith("hand_pose") and value.ndim == 2 and value.shape[1] != width:
                raise ParamsFileError(path, key, f"has {value.shape[1]} values per frame, expected {width} (15 "
                                      "joints x axis-angle): PCA hand poses need the model's hand components",
                                      "export with use_pca=False (full axis-angle hand poses), or drop the key")
            poses[:, start:start + width] = arrays[key] = _floats(path, key, value, (width,), frames)
            present.add(group)
    _check_finite(path, arrays)
    zeroed = tuple(group for group in ("jaw", "eyes", "hands") if group not in present)
    layout = "smplx-55" if present & {"jaw", "eyes"} else "smplh-52" if "hands" in present else "body-22"
    fps, key = _rate(path, archive)
    return _Raw(poses, trans, _betas(path, archive), "smplx-npz", None, fps, key, layout, zeroed, _gender(archive))


def _read(path: Path, data: bytes) -> _Raw | None:
    """The file's raw parameters, or None for a BEAT2 npz (read by :func:`beat2g1.beat2.load_motion`)."""
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ParamsFileError(path, "file name", f"has suffix {path.suffix!r}; SMPL-X parameter files are "
                              f"{' or '.join(SUFFIXES)}", "rename or convert the file (see beat2g1.smplx.params)")
    try:
        loaded = np.load(io.BytesIO(data), allow_pickle=False)
    except _READ_ERRORS as error:
        raise ParamsFileError(path, "file", f"cannot be read as {suffix} ({type(error).__name__}: {error}); it may be "
                              "truncated or hold a pickled object (never unpickled)", _EXPORT) from error
    if suffix == ".npy":
        if isinstance(loaded, np.lib.npyio.NpzFile):
            loaded.close()
            raise ParamsFileError(path, "file", "is an npz archive named .npy", "rename it to .npz")
        return _phuma(path, loaded)
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise ParamsFileError(path, "file", f"is a single array of shape {loaded.shape}, not an npz archive",
                              "rename a PHUMA (T, 69) array to .npy, or " + _EXPORT)
    with loaded as archive:
        keys = set(archive.files)
        if {"expressions", "model"} <= keys:
            return None
        if {"poses", "trans"} <= keys:
            return _amass(path, archive)
        if {"transl", "global_orient", "body_pose"} <= keys:
            return _smplx_layout(path, archive)
    raise ParamsFileError(path, "keys", f"match no supported layout (the file has {', '.join(sorted(keys))}); "
                          "expected poses + trans (AMASS), transl + global_orient + body_pose (smplx) or BEAT2's "
                          "poses, trans, betas, expressions, mocap_frame_rate, model, gender", _EXPORT)


# --- conversion and resampling ---------------------------------------------------------------------------------

def z_up_to_y_up(global_orient: np.ndarray, trans: np.ndarray, pelvis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact Z-up -> Y-up change of world for SMPL-X root parameters (module docstring), float64.

    Args:
        global_orient: ``(T, 3)`` axis-angle (rad) of the pelvis in the Z-up world.
        trans: ``(T, 3)`` root translation (m) in the Z-up world.
        pelvis: ``(3,)`` rest pelvis joint ``J0`` (m, model frame) of the subject's betas.

    Returns:
        ``(global_orient', trans')`` with ``global_orient' = R^T R_go`` and ``trans' = R^T (trans + J0) - J0``,
        ``R`` = :data:`Y_UP_TO_Z_UP`.
    """
    rotation = Rotation.from_matrix(Y_UP_TO_Z_UP.T) * Rotation.from_rotvec(np.asarray(global_orient, np.float64))
    pelvis = np.asarray(pelvis, dtype=np.float64)
    return rotation.as_rotvec(), (np.asarray(trans, dtype=np.float64) + pelvis) @ Y_UP_TO_Z_UP - pelvis


def resample(poses: np.ndarray, trans: np.ndarray, source_fps: float, target_fps: float = MOTION_FPS,
             expressions: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Resample axis-angle ``poses`` ``(T, 3J)`` (slerp per joint) and ``trans`` ``(T, 3)`` (and ``expressions``,
    linearly) from ``source_fps`` to frames at ``k / target_fps`` within the source's duration (module docstring).

    At the native rate the inputs themselves are returned; otherwise float64 arrays, in which output frames that
    fall on a source frame are that frame's values, bit for bit (``expressions`` None when not given).

    Raises:
        ValueError: fewer than 2 frames, a non-positive rate, or arrays that disagree on T.
    """
    poses, trans = np.asarray(poses), np.asarray(trans)
    frames = poses.shape[0]
    if frames < 2 or trans.shape[0] != frames or (expressions is not None and len(expressions) != frames):
        raise ValueError(f"resample: need at least 2 frames and the same T in every array, got poses {poses.shape}, "
                         f"trans {trans.shape}")
    if not (source_fps > 0 and target_fps > 0):
        raise ValueError(f"resample: rates must be > 0, got {source_fps} and {target_fps}")
    if source_fps == target_fps:
        return poses, trans, expressions
    lower, upper, weight = resampling_grid(frames, float(source_fps), float(target_fps))
    joints = poses.reshape(frames, -1, 3).astype(np.float64)
    a, b = joints[lower], joints[upper]
    slerped = slerp(Rotation.from_rotvec(a.reshape(-1, 3)), Rotation.from_rotvec(b.reshape(-1, 3)),
                    np.repeat(weight, a.shape[1])).as_rotvec()
    on_frame = weight == 0.0
    slerped = np.where(on_frame[:, None, None], a, slerped.reshape(a.shape)).reshape(len(lower), -1)

    def lerp(values: np.ndarray) -> np.ndarray:
        values = np.asarray(values, dtype=np.float64)
        mixed = values[lower] + weight[:, None] * (values[upper] - values[lower])
        return np.where(on_frame[:, None], values[lower], mixed)

    return slerped, lerp(trans), None if expressions is None else lerp(expressions)


# --- the loader ------------------------------------------------------------------------------------------------

def _up_axis(path: Path, raw: _Raw, flag: str | None) -> tuple[str, str]:
    if flag is not None and flag not in UP_AXES:
        raise ConventionError(path, "up_axis (flag)", f"is {flag!r}", "pass up_axis='y' or 'z' (--up-axis y|z)")
    if raw.up_axis is None:
        if flag is None:
            raise ConventionError(path, "up axis", f"cannot be told from a {raw.format} file (the smplx package "
                                  "layout stores no world convention)",
                                  "pass up_axis='y' or 'z' (--up-axis y|z): 'z' for AMASS-derived motion, 'y' for "
                                  "BEAT2/PHUMA-like capture")
        return flag, "flag"
    if flag is not None and flag != raw.up_axis:
        raise ConventionError(path, "up_axis (flag)", f"is {flag!r} but {raw.format} files are "
                              f"{raw.up_axis.upper()}-up", "drop the flag for this file (a flag is only needed for "
                              "smplx-npz files); keep files of different conventions in different folders")
    return raw.up_axis, "file format"


def _frame_rate(path: Path, raw: _Raw, flag: float | None) -> tuple[float, str]:
    if flag is not None and not (np.isfinite(flag) and flag > 0):
        raise ParamsRateError(path, "fps (flag)", f"is {flag}; expected a positive number of frames per second",
                              "pass the file's real rate, e.g. fps=120 (--fps 120)")
    if raw.fps is not None:
        if flag is not None and float(flag) != raw.fps:
            raise ConventionError(path, f"fps (flag) vs {raw.fps_key}", f"the flag says {flag:g} fps but the file "
                                  f"stores {raw.fps:g}", "drop the flag (the file's rate is used)")
        return raw.fps, "file"
    if flag is not None:
        return float(flag), "flag"
    if raw.format == "phuma-npy":
        return PHUMA_FPS, "file format"
    raise ConventionError(path, "frame rate", f"is not stored in this {raw.format} file (no "
                          f"{' / '.join(RATE_KEYS)} key)", "pass the rate with fps=N (--fps N)")


def _neutral_betas(betas: np.ndarray | None) -> np.ndarray:
    size = MIN_BETAS if betas is None else max(MIN_BETAS, betas.size)
    out = np.zeros(size, dtype=np.float32)
    if betas is not None:
        out[:betas.size] = betas
    return out


def _beat2(path: Path, sha256: str, up_axis: str | None, fps: float | None) -> tuple[Beat2Motion, MotionSource]:
    motion = load_motion(path, expected_fps=None)
    raw = _Raw(motion.poses, motion.trans, motion.betas, "beat2-npz", "y", float(motion.mocap_frame_rate),
               "mocap_frame_rate", "smplx-55", (), motion.gender)
    axis, axis_from = _up_axis(path, raw, up_axis)
    rate, rate_from = _frame_rate(path, raw, fps)
    if motion.num_frames < 2:
        raise ParamsFileError(path, "poses", f"has {motion.num_frames} frame; need at least 2", _EXPORT)
    poses, trans, expressions = resample(motion.poses, motion.trans, rate, MOTION_FPS, motion.expressions)
    out = Beat2Motion(poses=np.ascontiguousarray(poses, dtype=np.float32),
                      trans=np.ascontiguousarray(trans, dtype=np.float64), betas=motion.betas,
                      expressions=np.ascontiguousarray(expressions, dtype=np.float64), mocap_frame_rate=MOTION_FPS,
                      model=motion.model, gender=motion.gender)
    return out, MotionSource(str(path), sha256, "beat2-npz", axis, axis_from, rate, rate_from, "smplx-55", (), "file",
                             int(motion.betas.size), motion.num_frames, out.num_frames)


def load_params(path: str | os.PathLike[str], *, up_axis: str | None = None, fps: float | None = None,
                body_model: BodyModel | None = None) -> tuple[Beat2Motion, MotionSource]:
    """Read an SMPL-X parameter file (module docstring table) into BEAT2's conventions at 30 fps.

    Args:
        path: a ``.npy`` (PHUMA) or ``.npz`` (AMASS, smplx package, BEAT2) file.
        up_axis: ``"y"`` or ``"z"``, for files whose up axis the format does not fix (``smplx-npz``).
        fps: the source frame rate, for files that store none (replaces PHUMA's 30 fps convention).
        body_model: needed for Z-up files (the exact conversion uses the rest pelvis ``J0(betas)``).

    Returns:
        ``(motion, source)``: the motion (Y-up, 30 fps, BEAT2 dtypes; model ``"smplx"`` unless BEAT2) and what
        was read and assumed.

    Raises:
        ParamsFileError: missing or unreadable file, unknown suffix or key set, a missing key, a wrong shape or
            dtype, arrays disagreeing on T, fewer than 2 frames, or more betas than ``body_model`` has.
        ConventionError: the up axis or rate is unknown and no flag gives it, a flag contradicts the file, or a
            Z-up file without ``body_model``.
        ParamsRateError: a stored rate or ``fps`` that is not a positive number.
        NonFiniteParamsError: NaN/inf in the poses, translation or betas (names the fields and the first bad frame).
        MotionFileError: a bad BEAT2 file (as :func:`beat2g1.beat2.load_motion` raises).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ParamsFileError(path, "file", f"cannot be read ({error.strerror or error})", "check the path") from error
    sha256 = hashlib.sha256(data).hexdigest()
    raw = _read(path, data)
    if raw is None:
        return _beat2(path, sha256, up_axis, fps)
    axis, axis_from = _up_axis(path, raw, up_axis)
    rate, rate_from = _frame_rate(path, raw, fps)
    frames = raw.poses.shape[0]
    if frames < 2:
        raise ParamsFileError(path, "frames", f"the file has {frames} frame(s); need at least 2", _EXPORT)
    if raw.betas is not None and not np.isfinite(raw.betas).all():
        raise NonFiniteParamsError(path, "betas", f"{int((~np.isfinite(raw.betas)).sum())} NaN/inf shape "
                                   "coefficients", "re-export the file with finite betas, or delete the key")
    betas = _neutral_betas(raw.betas)
    if body_model is not None and betas.size > body_model.num_betas:
        raise ParamsFileError(path, "betas", f"has {betas.size} coefficients but the body model has "
                              f"{body_model.num_betas}", "use a body model with as many shape coefficients")
    poses, trans = raw.poses, raw.trans
    if axis == "z":
        if body_model is None:
            raise ConventionError(path, "up axis", f"is Z-up ({axis_from}); the exact conversion to BEAT2's Y-up "
                                  "world pivots about the rest pelvis J0(betas), which needs the body model",
                                  "pass body_model=load_body_model(...) (the CLI passes --body-model)")
        pelvis = rest_joints(body_model, betas)[0]
        poses = poses.copy()
        poses[:, 0:3], trans = z_up_to_y_up(poses[:, 0:3], trans, pelvis)
    poses, trans, _ = resample(poses, trans, rate, MOTION_FPS)
    motion = Beat2Motion(poses=np.ascontiguousarray(poses, dtype=np.float32),
                         trans=np.ascontiguousarray(trans, dtype=np.float64), betas=betas,
                         expressions=np.zeros((poses.shape[0], NUM_EXPRESSIONS)), mocap_frame_rate=MOTION_FPS,
                         model="smplx", gender=raw.gender)
    source = MotionSource(str(path), sha256, raw.format, axis, axis_from, rate, rate_from, raw.layout, raw.zeroed,
                          "neutral (missing)" if raw.betas is None else "file",
                          0 if raw.betas is None else int(raw.betas.size), frames, motion.num_frames)
    return motion, source


# --- folders of parameter files --------------------------------------------------------------------------------

def find_params_files(path: str | os.PathLike[str]) -> list[Path]:
    """``[path]`` for a file; for a folder, every ``.npy``/``.npz`` below it (dotfiles skipped), sorted.

    Raises:
        ParamsFileError: ``path`` does not exist.
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise ParamsFileError(path, "path", "is neither a file nor a folder", "pass a .npy/.npz file or a folder of "
                              "them")
    return sorted(p for p in path.rglob("*") if p.suffix.lower() in SUFFIXES and p.is_file()
                  and not any(part.startswith(".") for part in p.relative_to(path).parts))


def speaker_of(path: str | os.PathLike[str], root: str | os.PathLike[str]) -> str:
    """The speaker of a parameter file found under ``root``: its parent folder relative to ``root`` (parts joined
    by ``_``), or :data:`DEFAULT_SPEAKER` for a file directly in ``root`` (or ``root`` itself)."""
    path, root = Path(path), Path(root)
    parent = path.parent.relative_to(root) if root.is_dir() and path != root else Path()
    return "_".join(parent.parts) or DEFAULT_SPEAKER
