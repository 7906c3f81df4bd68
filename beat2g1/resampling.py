"""Resampling motion to another frame rate: one sampling grid and one rotation interpolation for every loader and
exporter.

Output frame ``k`` lies at ``t_k = k / target_fps`` for every ``t_k`` within the source's duration
``(T - 1) / source_fps`` (a 1e-9 tolerance absorbs round-off), i.e. at source position ``u_k = k source_fps /
target_fps``; a position within :data:`SNAP` frames of a whole frame *is* that frame (weight 0, so it can be copied
bit for bit).  Then ``lower = floor(u_k)``, ``upper = min(lower + 1, T - 1)`` and ``weight = u_k - lower``.
Positions are blended linearly, rotations by :func:`slerp` (constant angular velocity along the shortest arc).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: Source positions this close (frames) to a whole frame copy that frame.
SNAP = 1e-6


def resampling_grid(frames: int, source_fps: float, target_fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lower, upper, weight)`` per output frame for a source of ``frames`` frames (module docstring)."""
    count = int(np.floor((frames - 1) * target_fps / source_fps + 1e-9)) + 1
    position = np.arange(count) * source_fps / target_fps
    nearest = np.rint(position)
    position = np.where(np.abs(position - nearest) <= SNAP, nearest, position)
    lower = np.minimum(np.floor(position).astype(np.int64), frames - 1)
    return lower, np.minimum(lower + 1, frames - 1), position - lower


def slerp(start: Rotation, end: Rotation, weight: np.ndarray) -> Rotation:
    """``start exp(weight log(start^-1 end))`` per row: the shortest arc from ``start`` (weight 0) to ``end`` (1)."""
    return start * Rotation.from_rotvec((start.inv() * end).as_rotvec() * np.asarray(weight)[:, None])
