"""Kinematic replay of an exported mjlab motion in MuJoCo: each frame's base pose (body 0) and ``joint_pos`` set as
``qpos``, ``mj_kinematics`` run, every body's pose recorded; the recorded positions are compared with the file's
``body_pos_w`` (the demo then renders the file with :mod:`beat2g1.render`)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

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
