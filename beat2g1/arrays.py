"""Checking array arguments at the public boundary, with messages that say what was expected."""

from __future__ import annotations

import numpy as np

from beat2g1.errors import NonFiniteError

# Quaternions read from float32 files have norms off by ~1e-7; anything beyond this is a bug upstream.
UNIT_QUATERNION_TOLERANCE = 1e-5


def as_frames(name: str, value: object, width: int | tuple[int, ...], frames: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float64 array of shape ``(T, *width)``.

    Args:
        name: argument name used in error messages.
        value: array-like input.
        width: trailing shape, e.g. ``3`` for ``(T, 3)`` or ``(3, 3)`` for ``(T, 3, 3)``.
        frames: required T, when it must match another argument.

    Raises:
        ValueError: wrong rank or trailing shape or wrong frame count (a caller's bug).
        NonFiniteError: NaN/inf values (a numerical failure upstream, or bad data).
    """
    tail = (width,) if isinstance(width, int) else tuple(width)
    expected = "(T, " + ", ".join(map(str, tail)) + ")" if frames is None else str((frames, *tail))
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: expected a numeric array of shape {expected}, got {type(value).__name__}") from error
    if array.ndim != 1 + len(tail) or array.shape[1:] != tail:
        raise ValueError(f"{name}: expected shape {expected}, got {array.shape}")
    if frames is not None and array.shape[0] != frames:
        raise ValueError(f"{name}: expected shape {expected} (same T as the other inputs), got {array.shape}")
    if array.shape[0] == 0:
        raise ValueError(f"{name}: expected at least one frame, got shape {array.shape}")
    finite = np.isfinite(array)
    if not finite.all():
        bad_frames = np.flatnonzero(~finite.reshape(array.shape[0], -1).all(axis=1))
        raise NonFiniteError(
            f"{name}: {int((~finite).sum())} NaN/inf values in {bad_frames.size} frames "
            f"(first at frame {int(bad_frames[0])}); clean or drop those frames"
        )
    return np.ascontiguousarray(array)


def as_unit_quaternions(name: str, value: object, frames: int | None = None) -> np.ndarray:
    """Return ``(T, 4)`` wxyz quaternions, renormalised, after checking they are unit to 1e-5.

    Raises:
        ValueError: wrong shape, non-finite values, or a norm off by more than the tolerance.
    """
    quat = as_frames(name, value, 4, frames)
    norm = np.linalg.norm(quat, axis=1)
    off = np.abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE
    if off.any():
        first = int(np.flatnonzero(off)[0])
        raise ValueError(
            f"{name}: expected unit quaternions (w, x, y, z) with |norm - 1| <= {UNIT_QUATERNION_TOLERANCE}, "
            f"got {int(off.sum())} frames off (first at frame {first}, norm {norm[first]:.6g})"
        )
    return quat / norm[:, None]
