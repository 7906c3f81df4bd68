"""The subject's floor and foot contacts, from SMPL-X joints in the Z-up world.

Contact points ``p`` (in :data:`POINTS` order): heel = ankle joint, toe = foot (toe-base) joint, left
then right.  With ``r_p`` the point's rest-pose height above the subject's lowest rest vertex (so a
flat, planted foot has its points at ``floor + r_p``):

* clearance ``c_tp = z_tp - floor - r_p`` (m) and speed ``v_tp = |dp_tp/dt|`` (m/s, central differences);
* floor: per frame the lowest point ``m_t = min_p (z_tp - r_p)``; the floor is the median of ``m_t`` over
  the frames whose lowest point moves slower than ``enter_speed_m_s``.  A crouch leaves the feet where they
  are, a single outlier frame cannot move a median, and a floor not at 0 is simply found.  With fewer
  than ``min_floor_frames`` slow frames (a jump, a fall) the ``fallback_quantile`` of ``m_t`` over all
  frames is used instead, and ``floor_method`` says so;
* contact of a point (hysteresis, vectorised): a run of frames with ``c <= hold_height`` and
  ``v <= hold_speed`` that contains at least one frame with ``c <= enter_height`` and
  ``v <= enter_speed``, at least ``min_frames`` long.  A foot is planted when its heel or toe is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.motion.contact import runs
from beat2g1.retarget.config import ContactSpec
from beat2g1.smplx import JOINT_NAMES, JointPoses

#: Contact points: (name, SMPL-X joint), in the column order of every per-point array.
POINTS: tuple[tuple[str, str], ...] = (
    ("left_heel", "left_ankle"), ("left_toe", "left_foot"), ("right_heel", "right_ankle"), ("right_toe", "right_foot"),
)
POINT_JOINTS = np.array([JOINT_NAMES.index(joint) for _, joint in POINTS])


@dataclass(frozen=True)
class SubjectContacts:
    """Floor and per-frame contacts of one clip (subject side).

    Attributes:
        floor: world height of the subject's floor (m, Z-up).
        floor_method: ``"planted frames"`` or the fallback that was used, and why.
        clearance: ``(T, 4)`` height of each point above its planted height (m).
        speed: ``(T, 4)`` 3-D speed of each point (m/s).
        points: ``(T, 4)`` bool, point in contact (hysteresis).
    """

    floor: float
    floor_method: str
    clearance: np.ndarray
    speed: np.ndarray
    points: np.ndarray

    @property
    def planted(self) -> np.ndarray:
        """``(T, 2)`` bool, left/right foot planted (heel or toe in contact)."""
        return self.points[:, 0::2] | self.points[:, 1::2]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The per-frame labels to store with a clip: ``contacts (T, 4)`` uint8 in :data:`POINTS` order."""
        return {"contacts": self.points.astype(np.uint8)}


def _hysteresis(enter: np.ndarray, hold: np.ndarray, min_frames: int) -> np.ndarray:
    """Runs of ``hold`` (per column) that contain an ``enter`` frame and last ``min_frames`` or more."""
    out = np.zeros_like(hold)
    for column in range(hold.shape[1]):
        start, stop = runs(hold[:, column])
        entered = np.concatenate([[0], np.cumsum(enter[:, column])])
        keep = (entered[stop] > entered[start]) & (stop - start >= min_frames)
        mask = np.zeros(hold.shape[0] + 1, dtype=np.int32)
        np.add.at(mask, start[keep], 1)
        np.add.at(mask, stop[keep], -1)
        out[:, column] = np.cumsum(mask[:-1]) > 0
    return out


def detect_contacts(human: JointPoses, rest_heights: np.ndarray, fps: float, spec: ContactSpec) -> SubjectContacts:
    """Floor and contacts (module docstring) of ``human`` (Z-up) with the points' ``rest_heights (4,)`` (m)."""
    points = human.positions[:, POINT_JOINTS]                      # (T, 4, 3)
    frames = points.shape[0]
    relative = points[..., 2] - rest_heights                       # z_tp - r_p
    speed = (np.linalg.norm(np.gradient(points, 1.0 / fps, axis=0), axis=-1) if frames > 1
             else np.zeros((frames, len(POINTS))))
    lowest = relative.argmin(axis=1)
    per_frame = relative[np.arange(frames), lowest]
    slow = speed[np.arange(frames), lowest] <= spec.enter_speed_m_s
    if slow.sum() >= spec.min_floor_frames:
        floor, method = float(np.median(per_frame[slow])), "planted frames"
    else:
        floor = float(np.quantile(per_frame, spec.fallback_quantile))
        method = (f"no planted frame ({int(slow.sum())} slow frames < {spec.min_floor_frames}): "
                  f"{spec.fallback_quantile:g} quantile of the lowest foot point")
    clearance = relative - floor
    enter = (clearance <= spec.enter_height_m) & (speed <= spec.enter_speed_m_s)
    hold = (clearance <= spec.hold_height_m) & (speed <= spec.hold_speed_m_s)
    contact = _hysteresis(enter, hold, spec.min_frames)
    return SubjectContacts(floor, method, clearance, speed, contact)
