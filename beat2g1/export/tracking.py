"""The tracking-task motion of mjlab (``mjlab==1.6.0``): the arrays its ``MotionLoader`` reads from a motion ``.npz``.

Keys, as ``mjlab/scripts/csv_to_npz.py`` writes them and ``mjlab/tasks/tracking/mdp/commands.py`` reads them:
``fps`` ``(1,)`` float64; ``joint_pos``/``joint_vel`` ``(T, 29)`` float32 (rad, rad/s; the MJCF's hinge order, which
is the official order); ``body_pos_w`` ``(T, B, 3)``, ``body_quat_w`` ``(T, B, 4)`` (wxyz, ``w >= 0``),
``body_lin_vel_w``/``body_ang_vel_w`` ``(T, B, 3)`` float32 for every body of the MJCF in its order (MuJoCo body
``i + 1``, world excluded; B = 30), world frame, at the body frame's origin (MuJoCo ``xpos``/``xquat``).

Velocities follow mjlab's converter: ``joint_vel`` and the base linear velocity are ``np.gradient`` with spacing
``1/fps`` (central differences inside, one-sided at the two ends: ``torch.gradient``'s default); the base angular
velocity (world) is ``log(q_{t+1} q_{t-1}^*) / (2 dt)`` (the rotation vector), its first and last value
repeated.  The other bodies' velocities are what MuJoCo computes from that base twist and joint speeds (mjlab
writes them to the simulator and reads ``body_link_*_vel_w`` back): down the tree, ``w_b = w_p + a_b qd_b`` and
``v_b = v_p + w_p x (p_b - p_p) + (a_b qd_b) x (p_b - anchor_b)`` with ``a_b`` the hinge axis in the world.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.export.resample import QPOS_WIDTH, check_rate, resample_qpos
from beat2g1.robot import G1, fk
from beat2g1.rotations import matrix_to_quat_wxyz, quat_multiply, so3_log

#: The keys of an mjlab motion file, in the order mjlab's converter writes them.
MJLAB_KEYS = ("fps", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
#: The frame rate mjlab's ``csv_to_npz.py`` writes by default (``output_fps``).
MJLAB_DEFAULT_FPS = 50.0
MIN_FRAMES = 3  # the base angular velocity needs a frame on each side


def base_angular_velocity(quat_wxyz: np.ndarray, fps: float) -> np.ndarray:
    """``(T, 3)`` world angular velocity (rad/s) of a base orientation track, mjlab's definition (module docstring)."""
    conj = quat_wxyz[:-2] * np.array([1.0, -1.0, -1.0, -1.0])
    omega = so3_log(quat_multiply(quat_wxyz[2:], conj)) * (fps / 2.0)
    return np.concatenate([omega[:1], omega, omega[-1:]], axis=0)


def body_velocities(robot: G1, rotations: np.ndarray, positions: np.ndarray, base_lin: np.ndarray,
                    base_ang: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(linear, angular)`` world velocities ``(T, B, 3)`` of every body origin from the base twist (world, at the
    pelvis origin) and joint speeds ``qd (T, 29)``, propagated down the tree (module docstring)."""
    model = robot.model
    lin, ang = np.empty_like(positions), np.empty_like(positions)
    lin[:, 0], ang[:, 0] = base_lin, base_ang
    for b in range(1, robot.num_bodies):
        p, j = robot.body_parents[b], robot.body_joints[b]
        jid = model.body_jntadr[b + 1]
        axis = rotations[:, b] @ model.jnt_axis[jid]
        anchor = positions[:, b] + rotations[:, b] @ model.jnt_pos[jid]
        spin = axis * qd[:, j, None]
        ang[:, b] = ang[:, p] + spin
        lin[:, b] = (lin[:, p] + np.cross(ang[:, p], positions[:, b] - positions[:, p])
                     + np.cross(spin, positions[:, b] - anchor))
    return lin, ang


def mjlab_motion(qpos: np.ndarray, fps_in: float, fps_out: float, robot: G1) -> dict[str, np.ndarray]:
    """The mjlab motion arrays (module docstring) of ``qpos (T, 36)`` at ``fps_in``, resampled to ``fps_out``.

    Raises:
        ValueError: a rate <= 0, or fewer than 3 frames at ``fps_out``.
    """
    fps_out = check_rate(fps_out, "fps")
    motion = resample_qpos(qpos, fps_in, fps_out)
    if len(motion) < MIN_FRAMES:
        raise ValueError(f"fps: {len(qpos)} frames at {fps_in:g} fps give {len(motion)} frames at {fps_out:g} fps; "
                         f"mjlab's base angular velocity needs at least {MIN_FRAMES}")
    dt = 1.0 / fps_out
    root, quat, q = motion[:, :3], motion[:, 3:7], motion[:, 7:]
    poses = fk(root, quat, q, robot, sole_points=False)
    positions, rotations = np.ascontiguousarray(poses.positions), np.ascontiguousarray(poses.rotations)
    qd = np.gradient(q, dt, axis=0)
    lin, ang = body_velocities(robot, rotations, positions, np.gradient(root, dt, axis=0),
                               base_angular_velocity(quat, fps_out), qd)
    f32 = np.float32
    return {"fps": np.array([fps_out], dtype=np.float64), "joint_pos": q.astype(f32), "joint_vel": qd.astype(f32),
            "body_pos_w": positions.astype(f32), "body_quat_w": matrix_to_quat_wxyz(rotations).astype(f32),
            "body_lin_vel_w": lin.astype(f32), "body_ang_vel_w": ang.astype(f32)}


def write_mjlab(path: str | os.PathLike[str], motion: dict[str, np.ndarray]) -> Path:
    """Write the arrays as an uncompressed ``.npz`` (``np.savez``, like mjlab's converter), atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **{key: motion[key] for key in MJLAB_KEYS})
    return path


def qpos_from_mjlab(motion: dict[str, np.ndarray]) -> np.ndarray:
    """``(T, 36)`` float64 qpos back from an mjlab motion (pelvis = body 0)."""
    out = np.empty((len(motion["joint_pos"]), QPOS_WIDTH))
    out[:, :3], out[:, 3:7], out[:, 7:] = motion["body_pos_w"][:, 0], motion["body_quat_w"][:, 0], motion["joint_pos"]
    return out


__all__ = ["MJLAB_DEFAULT_FPS", "MJLAB_KEYS", "base_angular_velocity", "body_velocities",
           "mjlab_motion", "qpos_from_mjlab", "write_mjlab"]
