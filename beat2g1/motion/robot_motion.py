"""A G1 motion clip in configuration space: root pose and joint angles per frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.arrays import as_frames, as_unit_quaternions
from beat2g1.robot import NUM_JOINTS

#: The dataset's native frame rate (BEAT2 SMPL-X motion is 30 fps and is never resampled).
FPS = 30.0


def check_fps(fps: float) -> float:
    """Return ``fps`` as a float, or raise ``ValueError`` if it is not a positive finite number."""
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0.0:
        raise ValueError(f"fps: expected a positive frame rate in frames per second, got {fps}")
    return fps


@dataclass(frozen=True)
class RobotMotion:
    """``T`` frames of G1 configuration, validated on construction.

    Attributes:
        root_pos: ``(T, 3)`` pelvis position in metres, world frame, z up.
        root_quat_wxyz: ``(T, 4)`` unit pelvis orientation (w, x, y, z).
        q: ``(T, 29)`` joint angles in rad, official G1 order.
        fps: frames per second.
    """

    root_pos: np.ndarray
    root_quat_wxyz: np.ndarray
    q: np.ndarray
    fps: float = FPS

    def __post_init__(self) -> None:
        root_pos = as_frames("root_pos", self.root_pos, 3)
        frames = root_pos.shape[0]
        object.__setattr__(self, "root_pos", root_pos)
        object.__setattr__(self, "root_quat_wxyz", as_unit_quaternions("root_quat_wxyz", self.root_quat_wxyz, frames))
        object.__setattr__(self, "q", as_frames("q", self.q, NUM_JOINTS, frames))
        object.__setattr__(self, "fps", check_fps(self.fps))

    @classmethod
    def from_qpos(cls, qpos: np.ndarray, fps: float = FPS) -> RobotMotion:
        """From MuJoCo-layout ``(T, 36)`` qpos: xyz, quaternion wxyz, 29 joint angles."""
        qpos = as_frames("qpos", qpos, 7 + NUM_JOINTS)
        return cls(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], fps)

    @property
    def qpos(self) -> np.ndarray:
        """``(T, 36)`` MuJoCo-layout configuration."""
        return np.concatenate([self.root_pos, self.root_quat_wxyz, self.q], axis=1)

    @property
    def num_frames(self) -> int:
        return self.root_pos.shape[0]

    @property
    def duration(self) -> float:
        """Clip length in seconds, ``T / fps``."""
        return self.num_frames / self.fps
