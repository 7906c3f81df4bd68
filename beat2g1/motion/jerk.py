"""Body jerk as the paper defines it: third-order finite differences of world positions times fps^3."""

from __future__ import annotations

import numpy as np


def jerk_magnitudes(positions: np.ndarray, fps: float) -> np.ndarray:
    """``(B, T - 3)`` jerk magnitudes in m/s^3 of ``positions (T, B, 3)`` (m) sampled at ``fps``.

    ``j_t = (p_{t+3} - 3 p_{t+2} + 3 p_{t+1} - p_t) fps^3``, one value per valid frame-body pair;
    empty for fewer than 4 frames.  Works on the frame-last storage behind :class:`BodyPoses` views,
    where every difference is a contiguous vector operation.
    """
    p = np.asarray(positions).transpose(1, 2, 0)  # (B, 3, T)
    third = (p[..., 3:] - p[..., :-3]) + 3.0 * (p[..., 1:-2] - p[..., 2:-1])
    return np.sqrt(np.einsum("bit,bit->bt", third, third)) * fps**3
