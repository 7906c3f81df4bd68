"""One clip as every filter statistic sees it: the motion, its forward kinematics, and the audio length.

Forward kinematics is computed once per clip (:meth:`ClipKinematics.from_motion`) and shared by all
filters.  World frame: z up, ground plane z = 0.  Clips are canonicalised so that their lowest sole
point touches the ground, but no statistic assumes it: they report what they measure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.motion import RobotMotion
from beat2g1.robot import G1, BodyPoses, fk, load_g1


@dataclass(frozen=True, eq=False)
class ClipKinematics:
    """A clip's motion, world body poses and audio duration, checked to belong together.

    Attributes:
        motion: ``T`` frames of root pose and joint angles, with their frame rate.
        poses: ``fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot)`` with sole points.
        audio_seconds: length of the clip's audio in seconds.
        robot: the embodiment ``poses`` were computed with.
    """

    motion: RobotMotion
    poses: BodyPoses
    audio_seconds: float
    robot: G1

    def __post_init__(self) -> None:
        frames = self.motion.num_frames
        if self.poses.positions.shape[:2] != (frames, self.robot.num_bodies):
            raise ValueError(
                f"poses: expected body positions of shape ({frames}, {self.robot.num_bodies}, 3) for a "
                f"{frames}-frame motion, got {self.poses.positions.shape}; compute them with "
                "ClipKinematics.from_motion(motion, audio_seconds)"
            )
        if self.poses.sole_points is None:
            raise ValueError("poses: sole points are missing; call fk(..., sole_points=True)")
        if self.poses.asset_sha256 != self.robot.asset.sha256:
            raise ValueError(
                f"poses: computed with robot asset {self.poses.asset_sha256[:12]}, but robot is "
                f"{self.robot.asset.sha256[:12]} ({self.robot.asset.mjcf_path}); recompute them with this robot"
            )
        seconds = float(self.audio_seconds)
        if not np.isfinite(seconds) or seconds < 0.0:
            raise ValueError(f"audio_seconds: expected a finite length >= 0 s, got {self.audio_seconds!r}")
        object.__setattr__(self, "audio_seconds", seconds)

    @classmethod
    def from_motion(cls, motion: RobotMotion, audio_seconds: float, robot: G1 | None = None) -> ClipKinematics:
        """Compute the forward kinematics of ``motion`` (once) and bundle it with the audio length."""
        robot = robot or load_g1()
        poses = fk(motion.root_pos, motion.root_quat_wxyz, motion.q, robot, sole_points=True)
        return cls(motion=motion, poses=poses, audio_seconds=audio_seconds, robot=robot)

    @property
    def num_frames(self) -> int:
        return self.motion.num_frames

    @property
    def fps(self) -> float:
        return self.motion.fps
