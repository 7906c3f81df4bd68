"""Resampling G1 configurations to another frame rate: linear for positions and joints, slerp for the base.

Output frame ``k`` is at ``t_k = k / fps_out`` for every ``t_k <= (T - 1) / fps_in`` (the input's last frame time;
a 1e-9 s tolerance absorbs round-off), so the output keeps the input's last frame whenever it falls on the output
grid and resampling at the input's own rate returns the input bit for bit.  (mjlab's ``csv_to_npz.py`` uses
``arange(0, duration, dt)``, which always drops a grid point at ``duration``: one frame fewer at the native rate.)
Input time ``u = t_k * fps_in`` is split into ``i0 = floor(u)``, ``i1 = min(i0 + 1, T - 1)``, blend ``b = u - i0``.
"""

from __future__ import annotations

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.robot import NUM_JOINTS

QPOS_WIDTH = 7 + NUM_JOINTS
_TIME_TOLERANCE_S = 1e-9


def check_rate(fps: float, name: str = "fps") -> float:
    """``fps`` as a float; ``ValueError`` naming ``name`` unless it is a positive finite rate (frames/s)."""
    value = float(fps)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name}: expected a positive frame rate in frames per second, got {fps}")
    return value


def frame_blend(frames: int, fps_in: float, fps_out: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(i0, i1, blend)`` of the output frames (module docstring) for an input of ``frames`` frames."""
    fps_in, fps_out = check_rate(fps_in, "fps_in"), check_rate(fps_out, "fps_out")
    if frames < 1:
        raise ValueError(f"frames: expected at least one input frame, got {frames}")
    duration = (frames - 1) / fps_in
    count = int(np.floor(duration * fps_out + _TIME_TOLERANCE_S * fps_out)) + 1
    u = np.arange(count, dtype=np.float64) * (fps_in / fps_out)
    i0 = np.minimum(np.floor(u + _TIME_TOLERANCE_S * fps_in).astype(np.int64), frames - 1)
    i1 = np.minimum(i0 + 1, frames - 1)
    blend = np.clip(u - i0, 0.0, 1.0)
    return i0, i1, blend


def slerp(a: np.ndarray, b: np.ndarray, blend: np.ndarray) -> np.ndarray:
    """Shortest-arc spherical interpolation of unit quaternions ``(N, 4)`` (any component order) by ``blend (N,)``;
    a row with ``blend == 0`` returns ``a`` exactly, nearly equal rows interpolate linearly and renormalise."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    dot = np.sum(a * b, axis=1)
    b = np.where(dot[:, None] < 0.0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-8
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - blend, np.sin((1.0 - blend) * theta) / safe)
    wb = np.where(near, blend, np.sin(blend * theta) / safe)
    out = wa[:, None] * a + wb[:, None] * b
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return np.where((blend == 0.0)[:, None], a, out)


def resample_qpos(qpos: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """``(T, 36)`` MuJoCo qpos (xyz m, quaternion wxyz, 29 joints rad) at ``fps_in`` -> ``(T', 36)`` at
    ``fps_out`` (module docstring); the identity, bit for bit, when the rates are equal."""
    qpos = as_frames("qpos", qpos, QPOS_WIDTH)
    i0, i1, blend = frame_blend(len(qpos), fps_in, fps_out)
    if float(fps_in) == float(fps_out):
        return qpos.copy()
    w = blend[:, None]
    out = qpos[i0] * (1.0 - w) + qpos[i1] * w
    out[:, 3:7] = slerp(qpos[i0, 3:7], qpos[i1, 3:7], blend)
    exact = blend == 0.0
    out[exact] = qpos[i0[exact]]
    return out
