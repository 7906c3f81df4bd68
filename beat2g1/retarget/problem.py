"""The IK problem of one clip: what the per-frame pass and the whole-clip refinement both solve.

Objective, per frame ``t`` (mink's, :mod:`beat2g1.retarget.step`): the frame tasks ``k`` (body, cost vector
``c_k`` over mink's SE(3) error rows ``[v; w]``) towards targets ``(target_quat, target_pos)[t, k]``, except the
rows held exactly; and a posture task towards ``posture_target[t]`` (the knees: the subject's floored
flexion).  The refinement adds a second-difference penalty in the tangent space (:mod:`beat2g1.retarget.refine`).

Constraints, per frame:

* ``held[t, k, r]``: row ``r`` of task ``k``'s error is zero (a planted foot holds all six rows; a foot lifting
  or coming down at its landing spot holds ``v_x, v_y`` and the rotation and moves only vertically);
* ``floor[t, f]``: every sole point of foot ``f`` is at least this high (m; 0 on every frame, and above the
  benchmark's contact band on the frames where the foot travels horizontally);
* joint position limits and the motor table's speed limits;
* every protected pair of the collision model at least the clearance margin apart
  (:mod:`beat2g1.retarget.clearance`).

And, where balance is planned (:mod:`beat2g1.retarget.balance`), a centre-of-mass task: the robot's horizontal CoM
towards ``com_target[t]`` with cost ``com_cost`` per m (the refinement only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClipProblem:
    """Targets, costs and constraints of one clip (module docstring).

    Attributes:
        bodies: ``(K,)`` task bodies, indices into :attr:`G1.body_names`.
        costs: ``(K, 6)`` mink cost vectors (translation m^-1, rotation rad^-1).
        lm_damping: mink's per-task Levenberg-Marquardt factor.
        damping: mink's ``damping`` (added to every tangent coordinate).
        target_quat, target_pos: ``(T, K, 4)`` wxyz and ``(T, K, 3)`` m, world frame.
        held: ``(T, K, 6)`` bool, error rows satisfied exactly.
        posture_cost: ``(nv,)`` per tangent coordinate (0 on the free base).
        posture_target: ``(T, 29)`` rad.
        feet: ``(2,)`` task indices of the left and right foot (their bodies carry the sole points).
        floor: ``(T, 2)`` minimum sole-point height per foot (m).
        velocity: ``(29,)`` joint speed limits (rad/s).
        fps: frame rate (Hz).
        com_target: ``(T, 2)`` the horizontal centre-of-mass path the refinement tracks (m, world;
            :mod:`beat2g1.retarget.balance`), or None.
        com_cost: that task's cost per m.
        columns: ``(nv,)`` bool, the tangent coordinates the refinement moves (the others keep their values), or
            None for all.
    """

    bodies: np.ndarray
    costs: np.ndarray
    lm_damping: float
    damping: float
    target_quat: np.ndarray
    target_pos: np.ndarray
    held: np.ndarray
    posture_cost: np.ndarray
    posture_target: np.ndarray
    feet: np.ndarray
    floor: np.ndarray
    velocity: np.ndarray
    fps: float
    com_target: np.ndarray | None = None
    com_cost: float = 0.0
    columns: np.ndarray | None = None

    @property
    def num_frames(self) -> int:
        return self.target_pos.shape[0]

    def window(self, start: int, stop: int) -> ClipProblem:
        """The frames ``[start, stop)`` of this problem."""
        cut = slice(start, stop)
        return ClipProblem(
            bodies=self.bodies, costs=self.costs, lm_damping=self.lm_damping, damping=self.damping,
            target_quat=self.target_quat[cut], target_pos=self.target_pos[cut], held=self.held[cut],
            posture_cost=self.posture_cost, posture_target=self.posture_target[cut], feet=self.feet,
            floor=self.floor[cut], velocity=self.velocity, fps=self.fps,
            com_target=None if self.com_target is None else self.com_target[cut], com_cost=self.com_cost,
            columns=self.columns)
