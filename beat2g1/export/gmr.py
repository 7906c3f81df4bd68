"""GMR's robot-motion pickle (General Motion Retargeting, ``scripts/smplx_to_robot*.py``), read by its viewer
``scripts/vis_robot_motion.py`` and the trackers built on its output.

A pickled ``dict``: ``fps`` (an ``int`` when the rate is whole, as GMR writes 30), ``root_pos`` ``(T, 3)`` m,
``root_rot`` ``(T, 4)`` the base quaternion **xyzw** (GMR converts MuJoCo's wxyz on save), ``dof_pos`` ``(T, 29)``
rad in the MJCF's (official) order, ``local_body_pos`` ``(T, B, 3)`` every body's origin in the base frame
``R_baseᵀ (p_b - p_base)`` (m) and ``link_body_list`` the ``B`` body names in MJCF order.  Arrays are float64 so the
configuration reads back exactly.  The toolkit writes this format and never reads a pickle itself.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.atomic import atomic_path
from beat2g1.export.resample import QPOS_WIDTH
from beat2g1.robot import G1, fk

GMR_KEYS = ("fps", "root_pos", "root_rot", "dof_pos", "local_body_pos", "link_body_list")


def gmr_motion(qpos: np.ndarray, fps: float, robot: G1) -> dict:
    """The GMR dict (module docstring) of ``qpos (T, 36)`` at ``fps``."""
    qpos = as_frames("qpos", qpos, QPOS_WIDTH)
    poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=False)
    base = poses.rotations[:, 0]
    local = np.einsum("tji,tbj->tbi", base, poses.positions - poses.positions[:, :1])
    return {"fps": int(fps) if float(fps).is_integer() else float(fps), "root_pos": qpos[:, :3].copy(),
            "root_rot": qpos[:, 3:7][:, [1, 2, 3, 0]].copy(), "dof_pos": qpos[:, 7:].copy(),
            "local_body_pos": np.ascontiguousarray(local), "link_body_list": list(robot.body_names)}


def write_gmr(path: str | os.PathLike[str], motion: dict) -> Path:
    """Pickle ``motion`` (protocol 4, readable by Python >= 3.4), atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        pickle.dump({key: motion[key] for key in GMR_KEYS}, handle, protocol=4)
    return path
