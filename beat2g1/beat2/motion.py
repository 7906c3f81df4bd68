"""BEAT2 motion files ``smplxflame_30/<id>.npz``: SMPL-X body + FLAME expression parameters at 30 fps.

A real file (2_scott_0_1_1) holds exactly these keys:

=====================  =========  =========  ==================================================
key                    shape      dtype      meaning
=====================  =========  =========  ==================================================
``poses``              (T, 165)   float32    55 joints x axis-angle (rad), each local to its parent
``trans``              (T, 3)     float64    root translation (m), Y up
``betas``              (300,)     float32    SMPL-X shape coefficients, one set per sequence
``expressions``        (T, 100)   float64    FLAME expression coefficients
``mocap_frame_rate``   ()         int32      30
``model``              ()         <U9        ``'smplx2020'``
``gender``             ()         <U7        ``'neutral'``
=====================  =========  =========  ==================================================

The dtypes differ between keys, so :func:`load_motion` casts each key explicitly and :func:`save_motion` writes
the same dtypes back (uncompressed ``np.savez``, like the real files).
"""

from __future__ import annotations

import os
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.beat2.errors import FrameRateError, MotionFileError, NonFiniteFramesError

MOTION_FPS = 30
NUM_SMPLX_JOINTS = 55
POSE_WIDTH = 3 * NUM_SMPLX_JOINTS  # 165 axis-angle values per frame
NUM_EXPRESSIONS = 100
NUM_BETAS = 300  # what real BEAT2 files carry
MIN_BETAS = 10  # the smallest SMPL-X shape space; fewer cannot drive the body model
MOTION_KEYS = ("poses", "trans", "betas", "expressions", "mocap_frame_rate", "model", "gender")
# (key, frame width, dtype BEAT2 stores) for the per-frame arrays; poses defines T.
_FRAME_ARRAYS = (
    ("poses", POSE_WIDTH, np.float32),
    ("trans", 3, np.float64),
    ("expressions", NUM_EXPRESSIONS, np.float64),
)
_READ_ERRORS = (zipfile.BadZipFile, EOFError, ValueError, OSError, zlib.error)
_REDOWNLOAD = "re-download the file from the BEAT2 release (H-Liu1997/BEAT2), or re-export it with save_motion"


@dataclass(frozen=True, eq=False)
class Beat2Motion:
    """One BEAT2 motion sequence, with BEAT2's dtypes.

    Attributes:
        poses: ``(T, 165)`` float32, 55 SMPL-X joints x axis-angle (rad), each local to its parent;
            columns ``[0:3]`` pelvis (global orient), ``[3:66]`` body, ``[66:69]`` jaw, ``[69:75]`` eyes,
            ``[75:120]`` left hand, ``[120:165]`` right hand.
        trans: ``(T, 3)`` float64 root translation (m).
        betas: ``(B,)`` float32 shape coefficients, ``B >= 10`` (300 in real files).
        expressions: ``(T, 100)`` float64 FLAME expression coefficients.
        mocap_frame_rate: frames per second (30).
        model: body model name, ``'smplx2020'``.
        gender: body model gender, ``'neutral'``.
    """

    poses: np.ndarray
    trans: np.ndarray
    betas: np.ndarray
    expressions: np.ndarray
    mocap_frame_rate: int
    model: str
    gender: str

    @property
    def num_frames(self) -> int:
        """T, the number of frames."""
        return int(self.poses.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds, ``T / mocap_frame_rate``."""
        return self.num_frames / self.mocap_frame_rate

    def slice(self, start: int, stop: int) -> Beat2Motion:
        """Frames ``[start, stop)`` (views, not copies); ``betas`` and the metadata are shared.

        Raises:
            ValueError: unless ``0 <= start < stop <= num_frames``.
        """
        if not 0 <= start < stop <= self.num_frames:
            raise ValueError(f"Beat2Motion.slice: need 0 <= start < stop <= {self.num_frames} (the number of "
                             f"frames), got start={start}, stop={stop}")
        return replace(self, poses=self.poses[start:stop], trans=self.trans[start:stop],
                       expressions=self.expressions[start:stop])


def _frame_array(path: Path, raw: Mapping[str, np.ndarray], key: str, width: int, dtype: type,
                 frames: int | None) -> np.ndarray:
    value = raw[key]
    expected = f"(T, {width})" if frames is None else f"({frames}, {width}) (the same T as poses)"
    if value.dtype.kind != "f":
        raise MotionFileError(path, key, f"expected floating-point values, got dtype {value.dtype}", _REDOWNLOAD)
    if value.ndim != 2 or value.shape[1] != width:
        raise MotionFileError(path, key, f"expected shape {expected}, got {value.shape}", _REDOWNLOAD)
    if frames is not None and value.shape[0] != frames:
        raise MotionFileError(path, key, f"expected shape {expected}, got {value.shape}: the per-frame arrays "
                              "disagree on the number of frames", _REDOWNLOAD)
    if value.shape[0] == 0:
        raise MotionFileError(path, key, "has no frames (shape (0, ...))", _REDOWNLOAD)
    return np.ascontiguousarray(value, dtype=dtype)


def _text(path: Path, raw: Mapping[str, np.ndarray], key: str) -> str:
    value = raw[key]
    if value.ndim != 0 or value.dtype.kind not in "US":
        raise MotionFileError(path, key, f"expected a 0-d string array (like np.array('smplx2020')), got dtype "
                              f"{value.dtype} shape {value.shape}", _REDOWNLOAD)
    item = value[()]
    return item.decode("ascii", errors="replace") if isinstance(item, bytes) else str(item)


def _frame_rate(path: Path, raw: Mapping[str, np.ndarray], expected_fps: int | None) -> int:
    value = raw["mocap_frame_rate"]
    if value.size != 1 or value.dtype.kind not in "iuf":
        raise MotionFileError(path, "mocap_frame_rate", f"expected a single number (0-d int32 in BEAT2), got "
                              f"dtype {value.dtype} shape {value.shape}", _REDOWNLOAD)
    fps = float(value.reshape(()))
    if expected_fps is not None and fps != expected_fps:
        raise FrameRateError(path, "mocap_frame_rate", f"is {fps:g} fps, expected {expected_fps}",
                             f"resample the motion to {expected_fps} fps, or pass expected_fps={fps:g} if this "
                             "rate is intended")
    if not (fps > 0 and fps.is_integer()):
        raise FrameRateError(path, "mocap_frame_rate", f"is {fps:g}; expected a positive whole number of frames "
                             "per second", f"resample the motion to {MOTION_FPS} fps")
    return int(fps)


def _checked(path: Path, raw: Mapping[str, np.ndarray], expected_fps: int | None) -> Beat2Motion:
    """Validate raw key -> array data and cast it to BEAT2's dtypes (``expected_fps=None``: any whole rate)."""
    arrays: dict[str, np.ndarray] = {}
    for key, width, dtype in _FRAME_ARRAYS:
        frames = None if key == "poses" else arrays["poses"].shape[0]
        arrays[key] = _frame_array(path, raw, key, width, dtype, frames)
    betas = raw["betas"]
    if betas.dtype.kind != "f" or betas.ndim != 1 or betas.size < MIN_BETAS:
        raise MotionFileError(path, "betas", f"expected a float vector of shape (B,) with B >= {MIN_BETAS} "
                              f"({NUM_BETAS} in BEAT2), got dtype {betas.dtype} shape {betas.shape}", _REDOWNLOAD)
    betas = np.ascontiguousarray(betas, dtype=np.float32)
    if not np.isfinite(betas).all():
        raise MotionFileError(path, "betas", f"{int((~np.isfinite(betas)).sum())} NaN/inf shape coefficients",
                              _REDOWNLOAD)
    fps = _frame_rate(path, raw, expected_fps)
    bad = {key: ~np.isfinite(array).all(axis=1) for key, array in arrays.items()}
    bad_frames = np.flatnonzero(np.logical_or.reduce(list(bad.values())))
    if bad_frames.size:
        keys = ", ".join(key for key, mask in bad.items() if mask.any())
        raise NonFiniteFramesError(
            path, keys, f"NaN/inf values in {bad_frames.size} of {arrays['poses'].shape[0]} frames (first bad frame "
            f"{int(bad_frames[0])})", "re-export the take, or use only the finite frames via Beat2Motion.slice")
    return Beat2Motion(poses=arrays["poses"], trans=arrays["trans"], betas=betas,
                       expressions=arrays["expressions"], mocap_frame_rate=fps,
                       model=_text(path, raw, "model"), gender=_text(path, raw, "gender"))


def load_motion(path: str | os.PathLike[str], expected_fps: int = MOTION_FPS) -> Beat2Motion:
    """Read a BEAT2 motion ``.npz`` (``allow_pickle=False``) and cast each key to BEAT2's dtype.

    Raises:
        MotionFileError: the file is missing, unreadable or truncated, is not an npz archive, lacks a key of
            :data:`MOTION_KEYS`, or a key has the wrong shape or dtype kind (the message names the key, the
            expected and the actual shape); ``poses``, ``trans`` and ``expressions`` disagree on T.
        FrameRateError: ``mocap_frame_rate != expected_fps``.
        NonFiniteFramesError: NaN/inf in ``poses``, ``trans`` or ``expressions`` (names the first bad frame and
            the number of bad frames).
    """
    path = Path(path)
    if not path.is_file():
        raise MotionFileError(path, "file", "does not exist", "check the path (BEAT2 keeps motion in smplxflame_30/)")
    try:
        archive = np.load(path, allow_pickle=False)
    except _READ_ERRORS as error:
        raise MotionFileError(path, "file", f"cannot be read as an npz archive ({type(error).__name__}: {error})",
                              _REDOWNLOAD) from error
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise MotionFileError(path, "file", f"is a single .npy array of shape {archive.shape}, not an npz archive "
                              f"with keys {', '.join(MOTION_KEYS)}", _REDOWNLOAD)
    with archive:
        missing = [key for key in MOTION_KEYS if key not in archive.files]
        if missing:
            raise MotionFileError(path, ", ".join(missing), f"key missing (the file has {', '.join(archive.files)})",
                                  _REDOWNLOAD)
        raw: dict[str, np.ndarray] = {}
        for key in MOTION_KEYS:
            try:
                raw[key] = archive[key]
            except _READ_ERRORS as error:
                raise MotionFileError(path, key, f"cannot be read ({type(error).__name__}: {error}); the file is "
                                      "probably truncated or corrupt", _REDOWNLOAD) from error
    return _checked(path, raw, expected_fps)


def save_motion(path: str | os.PathLike[str], motion: Beat2Motion) -> None:
    """Write ``motion`` as a BEAT2 ``.npz``: exactly :data:`MOTION_KEYS` with BEAT2's dtypes, uncompressed.

    ``poses``/``betas`` float32, ``trans``/``expressions`` float64, ``mocap_frame_rate`` 0-d int32, ``model`` and
    ``gender`` 0-d ``<U`` arrays.  The file is written beside ``path`` and moved into place atomically, and it is
    checked exactly as :func:`load_motion` checks (any whole positive frame rate), so what is written loads back.

    Raises:
        MotionFileError: ``motion`` would not make a valid BEAT2 file (wrong shapes, NaN/inf, ...).
    """
    path = Path(path)
    raw = {key: np.asarray(getattr(motion, key)) for key in MOTION_KEYS}
    checked = _checked(path, raw, expected_fps=None)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, poses=checked.poses, trans=checked.trans, betas=checked.betas,
                 expressions=checked.expressions, mocap_frame_rate=np.array(checked.mocap_frame_rate, dtype=np.int32),
                 model=np.array(checked.model), gender=np.array(checked.gender))
