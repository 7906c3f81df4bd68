"""Resampling G1 configurations to another frame rate: linear for positions and joints, slerp for the base
quaternion, on the toolkit's one sampling grid (:mod:`beat2g1.resampling`).

The output keeps the input's last frame whenever it falls on the output grid, and resampling at the input's own
rate returns the input bit for bit.  (mjlab's ``csv_to_npz.py`` uses ``arange(0, duration, dt)``, which always drops
a grid point at ``duration``: one frame fewer at the native rate.)
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from beat2g1.arrays import as_frames
from beat2g1.resampling import resampling_grid, slerp
from beat2g1.robot import NUM_JOINTS

QPOS_WIDTH = 7 + NUM_JOINTS


def check_rate(fps: float, name: str = "fps") -> float:
    """``fps`` as a float; ``ValueError`` naming ``name`` unless it is a positive finite rate (frames/s)."""
    value = float(fps)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name}: expected a positive frame rate in frames per second, got {fps}")
    return value


def resample_qpos(qpos: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """``(T, 36)`` MuJoCo qpos (xyz m, quaternion wxyz, 29 joints rad) at ``fps_in`` -> ``(T', 36)`` at
    ``fps_out`` (module docstring); the identity, bit for bit, when the rates are equal."""
    qpos = as_frames("qpos", qpos, QPOS_WIDTH)
    fps_in, fps_out = check_rate(fps_in, "fps_in"), check_rate(fps_out, "fps_out")
    if fps_in == fps_out:
        return qpos.copy()
    i0, i1, blend = resampling_grid(len(qpos), fps_in, fps_out)
    w = blend[:, None]
    out = qpos[i0] * (1.0 - w) + qpos[i1] * w
    start = qpos[i0, 3:7]
    quat = slerp(Rotation.from_quat(start, scalar_first=True), Rotation.from_quat(qpos[i1, 3:7], scalar_first=True),
                 blend).as_quat(scalar_first=True)
    out[:, 3:7] = np.where(np.sum(quat * start, axis=1, keepdims=True) < 0.0, -quat, quat)  # the input's hemisphere
    exact = blend == 0.0
    out[exact] = qpos[i0[exact]]
    return out
