"""The G1 motion CSV of the public LAFAN1 G1 retargeting (what mjlab's ``scripts/csv_to_npz.py`` converts).

One row per frame, no header, comma-separated: ``x, y, z`` (m, world, z up), ``qx, qy, qz, qw`` (the base
orientation, scalar **last**: mjlab's loader reorders columns ``[3, 0, 1, 2]`` to wxyz) and the 29 joint angles (rad)
in the official order, at the clip's native rate (30 fps; mjlab's ``--input-fps`` default).  Numbers are written
with 17 significant digits, so a float64 qpos reads back bit for bit.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.atomic import atomic_path
from beat2g1.export.resample import QPOS_WIDTH

_WXYZ_TO_XYZW = [1, 2, 3, 0]
_XYZW_TO_WXYZ = [3, 0, 1, 2]


def csv_rows(qpos: np.ndarray) -> np.ndarray:
    """``(T, 36)`` CSV rows (module docstring) of MuJoCo ``qpos (T, 36)``."""
    qpos = as_frames("qpos", qpos, QPOS_WIDTH)
    rows = qpos.copy()
    rows[:, 3:7] = qpos[:, 3:7][:, _WXYZ_TO_XYZW]
    return rows


def write_csv(path: str | os.PathLike[str], qpos: np.ndarray) -> Path:
    """Write ``qpos`` as the CSV of the module docstring, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, csv_rows(qpos), fmt="%.17g", delimiter=",")
    return path


def read_csv(path: str | os.PathLike[str]) -> np.ndarray:
    """``(T, 36)`` float64 qpos (quaternion wxyz) back from such a CSV; ``ValueError`` names the file."""
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    if rows.shape[1] != QPOS_WIDTH:
        raise ValueError(f"{path}: expected {QPOS_WIDTH} columns (x,y,z,qx,qy,qz,qw, 29 joints), got {rows.shape[1]}")
    qpos = rows.copy()
    qpos[:, 3:7] = rows[:, 3:7][:, _XYZW_TO_WXYZ]
    return qpos
