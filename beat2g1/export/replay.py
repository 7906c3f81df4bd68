"""Kinematic replay of an exported mjlab motion in MuJoCo: each frame's base pose (body 0) and ``joint_pos`` set as
``qpos``, ``mj_kinematics`` run, every body's pose recorded; the recorded positions are compared with the file's
``body_pos_w`` and can be drawn as an animated WebP (stick figures of :mod:`beat2g1.preview`)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from beat2g1.preview import draw_pose
from beat2g1.robot import G1, BodyPoses


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """Body poses MuJoCo computed from an exported file, and their largest distance (m) to its ``body_pos_w``."""

    poses: BodyPoses
    fps: float
    max_deviation_m: float


def replay_mjlab(path: str | os.PathLike[str], robot: G1) -> ReplayResult:
    """Replay the mjlab motion file ``path`` in MuJoCo (module docstring); read without pickle."""
    with np.load(path, allow_pickle=False) as data:
        joints, body_pos, body_quat = data["joint_pos"], data["body_pos_w"], data["body_quat_w"]
        fps = float(data["fps"][0])
    model, state = robot.model, mujoco.MjData(robot.model)
    frames = len(joints)
    positions = np.empty((frames, robot.num_bodies, 3))
    rotations = np.empty((frames, robot.num_bodies, 3, 3))
    for t in range(frames):
        state.qpos[:3], state.qpos[3:7], state.qpos[7:] = body_pos[t, 0], body_quat[t, 0], joints[t]
        mujoco.mj_kinematics(model, state)
        positions[t] = state.xpos[1:]
        rotations[t] = state.xmat[1:].reshape(-1, 3, 3)
    poses = BodyPoses(positions, rotations, None, robot.body_names, robot.asset.sha256)
    return ReplayResult(poses, fps, float(np.abs(positions - body_pos).max()))


def write_replay_animation(result: ReplayResult, robot: G1, path: str | os.PathLike[str], title: str,
                           seconds: float = 4.0, frame_rate: float = 10.0) -> Path:
    """An animated WebP of the first ``seconds`` of a replay at ``frame_rate`` frames/s.

    Raises:
        OSError: OpenCV could not write the file.
    """
    step = max(1, int(round(result.fps / frame_rate)))
    picks = np.arange(0, min(len(result.poses.positions), int(seconds * result.fps)), step)
    animation = cv2.Animation()
    animation.frames = [draw_pose(robot, result.poses, int(t), f"{title} {t / result.fps:.1f} s") for t in picks]
    animation.durations = [int(round(1000.0 * step / result.fps))] * len(picks)
    animation.loop_count = 0
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwriteanimation(str(path), animation, [cv2.IMWRITE_WEBP_QUALITY, 80]):
        raise OSError(f"{path}: OpenCV could not write the replay animation (is WebP supported by this cv2 build?)")
    return path
