"""A camera that follows the pelvis without jitter.

The camera looks at ``(x̃_t, ỹ_t, h)``: the pelvis's horizontal path low-passed with a zero-phase Gaussian of
standard deviation :attr:`CameraConfig.follow_sigma_s` (seconds; ``scipy.ndimage.gaussian_filter1d``, edges held),
at a fixed height ``h``, so gestures, sway and mocap jitter never shake the view while a step across the room is
followed.  Distance, azimuth and elevation are constant: azimuth is in degrees about +z from +x (MuJoCo's
convention: the camera *looks along* that direction), so 180° looks at a robot facing +x (a canonical clip's
initial heading) from the front, and the default 150° from its front right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """The follow camera (module docstring).

    Attributes:
        distance_m: camera to look-at point, metres (2.6: the 1.3 m robot fills ~3/4 of a 45° view).
        azimuth_deg: view direction about +z from +x, degrees.
        elevation_deg: view direction above the horizontal, degrees (negative: looking down).
        look_height_m: height of the look-at point, metres (mid-torso of the standing G1).
        follow_sigma_s: standard deviation of the Gaussian low-pass of the pelvis path, seconds.
    """

    distance_m: float = 2.6
    azimuth_deg: float = 150.0
    elevation_deg: float = -12.0
    look_height_m: float = 0.72
    follow_sigma_s: float = 0.8


def look_at_points(root_pos: np.ndarray, fps: float, config: CameraConfig = CameraConfig()) -> np.ndarray:
    """``(T, 3)`` look-at points (m) for a pelvis path ``root_pos (T, 3)`` at ``fps`` frames/s (module docstring)."""
    root = np.asarray(root_pos, dtype=np.float64).reshape(-1, 3)
    sigma = config.follow_sigma_s * float(fps)
    horizontal = gaussian_filter1d(root[:, :2], sigma, axis=0, mode="nearest") if sigma > 0 else root[:, :2]
    return np.column_stack([horizontal, np.full(len(root), config.look_height_m)])
