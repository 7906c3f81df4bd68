"""Shared fixtures of the filter tests: the default configuration, the collision checker, clip builders."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.motion import RobotMotion
from filters import ClipKinematics, FilterConfig, SelfCollisionChecker, load_config
from filters.synthetic import standing_motion


@pytest.fixture(scope="session")
def config() -> FilterConfig:
    return load_config()


@pytest.fixture(scope="session")
def checker(robot) -> SelfCollisionChecker:
    return SelfCollisionChecker.for_robot(robot)


def clip_of(motion: RobotMotion, robot, audio_seconds: float | None = None) -> ClipKinematics:
    """The clip of a motion, with audio as long as the motion unless given."""
    return ClipKinematics.from_motion(motion, motion.duration if audio_seconds is None else audio_seconds, robot)


def standing_with(robot, frames: int, q: np.ndarray | None = None, root_pos: np.ndarray | None = None,
                  fps: float = 30.0) -> RobotMotion:
    """The standing pose for ``frames`` frames, with joint angles and/or root positions replaced."""
    base = standing_motion(frames, robot, fps)
    return RobotMotion(base.root_pos if root_pos is None else root_pos, base.root_quat_wxyz,
                       base.q if q is None else q, fps)
