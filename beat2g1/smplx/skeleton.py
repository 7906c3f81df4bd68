"""The SMPL-X 55-joint skeleton: joint names, parent array and named joint indices.

Joint order and parents follow the SMPL-X model file (``kintree_table[0]``, root entry forced to -1) and
``smplx/joint_names.py`` ``JOINT_NAMES[:55]``: 22 body joints (0-21), jaw and eyes (22-24), then 15 joints
per hand (index, middle, pinky, ring, thumb; three joints each, the first hanging off the wrist).

Naming gotcha: ``left_foot``/``right_foot`` (10/11) are the **toe-base** joints; the ankles are 7/8.
"""

from __future__ import annotations

import numpy as np

_BODY_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle", "right_ankle",
    "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head", "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "jaw", "left_eye_smplhf",
    "right_eye_smplhf",
)
#: Finger chains in SMPL-X index order (each three joints, ``<side>_<finger>1..3``).
FINGERS: tuple[str, ...] = ("index", "middle", "pinky", "ring", "thumb")

#: The 55 skeleton joint names, in index order.
JOINT_NAMES: tuple[str, ...] = _BODY_NAMES + tuple(
    f"{side}_{finger}{k}" for side in ("left", "right") for finger in FINGERS for k in (1, 2, 3)
)
NUM_JOINTS = 55
NUM_BODY_JOINTS = 25  # 0-24: trunk, limbs, jaw and eyes (everything but the fingers)

#: Parent of each joint (-1 for the root), as in the model file's ``kintree_table[0]``.
PARENTS: np.ndarray = np.array(
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
     20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
     21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53],
    dtype=np.int64,
)
PARENTS.setflags(write=False)

PELVIS = 0
LEFT_HIP = 1
RIGHT_HIP = 2
SPINE1 = 3
LEFT_KNEE = 4
RIGHT_KNEE = 5
SPINE2 = 6
LEFT_ANKLE = 7
RIGHT_ANKLE = 8
SPINE3 = 9
LEFT_FOOT = 10  # toe base
RIGHT_FOOT = 11  # toe base
NECK = 12
LEFT_COLLAR = 13
RIGHT_COLLAR = 14
HEAD = 15
LEFT_SHOULDER = 16
RIGHT_SHOULDER = 17
LEFT_ELBOW = 18
RIGHT_ELBOW = 19
LEFT_WRIST = 20
RIGHT_WRIST = 21
JAW = 22
LEFT_EYE = 23
RIGHT_EYE = 24
LEFT_HAND_JOINTS: tuple[int, ...] = tuple(range(25, 40))
RIGHT_HAND_JOINTS: tuple[int, ...] = tuple(range(40, 55))


def finger_joints(side: str, finger: str) -> tuple[int, int, int]:
    """Indices of ``<side>_<finger>1..3``, e.g. ``finger_joints("left", "thumb") == (37, 38, 39)``.

    Raises:
        ValueError: ``side`` not ``"left"``/``"right"`` or ``finger`` not one of :data:`FINGERS`.
    """
    if side not in ("left", "right") or finger not in FINGERS:
        raise ValueError(f"finger_joints: expected side in ('left', 'right') and finger in {FINGERS}, "
                         f"got {side!r}, {finger!r}")
    first = 25 + 15 * (side == "right") + 3 * FINGERS.index(finger)
    return first, first + 1, first + 2


def _check() -> None:
    assert len(JOINT_NAMES) == NUM_JOINTS == PARENTS.size
    assert all(PARENTS[j] < j for j in range(1, NUM_JOINTS))
    assert JOINT_NAMES[LEFT_FOOT] == "left_foot" and JOINT_NAMES[RIGHT_EYE] == "right_eye_smplhf"


_check()
