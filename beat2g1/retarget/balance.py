"""Balance by construction: a centre-of-mass path whose ZMP stays in the planted feet, carried by the refinement.

After the whole-clip refinement the robot's centre of mass ``c_t`` (:func:`beat2g1.robot.jacobians.centre_of_mass`)
follows the subject's scaled pelvis while the planted feet stay where the plan put them, and its ZMP leaves the
feet (the real BEAT2 take, v3: on 0-46 % of a clip's frames).  This module plans a horizontal correction ``u_t``
(m, ``(T, 2)``) of that path, the convex quadratic programme

    min_u  1/2 sum_t |u_t|^2 + 1/2 w sum_t |u_{t+1} - 2 u_t + u_{t-1}|^2
    s.t.   n . (p_t + u_t - k_t (D u)_t) <= h_t(n) - m      (the ZMP inside the support, ``zmp_margin_m`` inside)

over every frame with a foot in stance, for every edge normal ``n`` of the support polygon (the hull of the sole
rectangles of the feet the plan holds flat, :func:`beat2g1.dynamics.series.support_corners`, the balance filter's
own outline; :func:`beat2g1.dynamics.support.support_halfplanes`).  ``p_t`` is the clip's ZMP: the cart-table ZMP
(Kajita et al. 2003) ``c_t - k_t (D c)_t`` with ``k_t = z_t / (g + (D z)_t)``, ``z_t`` the CoM height and ``D`` the
balance filter's own Savitzky-Golay second derivative (:func:`savgol_operator`), plus what the filter's multibody
ZMP (:func:`beat2g1.dynamics.physical_series`) adds to it, the bodies' angular momentum (p50 1.3 cm, p95 6 cm on a
real BEAT2 clip), held fixed.  The correction changes that offset a little, so the plan is made once per round,
each on the last round's refined clip (the second round takes the real take's ZMP outside share from 0-27 % to
0-10 %, measured).  The refinement (:mod:`beat2g1.retarget.refine`) tracks ``c_t + u_t`` as a task of cost
``com_cost`` through the CoM Jacobian with the feet held exactly: the pelvis and torso deviate to carry it.

Only the ZMP is constrained, not the CoM: physics bounds the ZMP, while a CoM outside a single stance foot is what
stepping does.  On the real take the speaker's feet are 0.3-0.58 m apart with 9-11 frames of double support between
steps; rows keeping the CoM inside the stance foot made the programme infeasible there, and as a soft cost they
asked shifts the held feet cannot reach (measured).  The first and last half-windows of the clip are not
constrained: their accelerations are the end windows' extrapolations, met only by a jolt (a 1.7x torque peak on a
clean sample clip, measured).

It is solved by semi-smooth Newton on the quadratic penalty (``penalty`` per m^2 of violation): each step solves the
sparse normal equations with the rows violated at the current point, then a backtracking line search on the
penalised objective, until the violated set repeats (about 10 ms for a 300-frame clip).

Where balance cannot be met it falls back, each with its reason in the report: a stretch where the subject's own CoM
stays outside the hull of both its feet, whatever they touch (by more than ``lean_tolerance_m`` for longer than
``lean_seconds``: it leans on something the robot does not have), and a stretch whose correction would exceed
``max_shift_m`` (a foot the plan lifts still bears the subject's weight), keep their path, and the balance filter
decides; a plan whose ZMP rows still miss by more than ``infeasible_m`` is kept as the least-violating path and
counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sparse
from scipy.linalg import solveh_banded
from scipy.ndimage import binary_dilation

from beat2g1.dynamics.derivatives import savgol_coefficients
from beat2g1.dynamics.series import SOLE_PAIRS, DynamicsConfig, physical_series, support_corners
from beat2g1.dynamics.support import support_halfplanes
from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import runs
from beat2g1.robot import G1, fk
from beat2g1.robot.jacobians import centre_of_mass

GRAVITY = 9.81


@dataclass(frozen=True)
class BalanceSpec:
    """Balance settings (module docstring), metres, seconds and cost units."""

    zmp_margin_m: float = 0.01      # m: the planned ZMP this far inside the support, for what a second round of
    #                                 planning does not correct (the multibody offset moves with the correction)
    smoothness: float = 30.0        # w, per (m per frame^2)^2 of the correction's second difference
    penalty: float = 1e6            # per m^2 of a ZMP row's violation
    iterations: int = 30            # active-set rounds at most
    com_cost: float = 300.0         # the refinement's CoM task, per m (the pelvis task's is 30)
    carriers: tuple[str, ...] = ("hip", "knee", "ankle", "waist")   # joints (name fragments) that, with the free
    #                                 base, carry the CoM: the balance refinement moves only these, the arms keep
    #                                 their refined angles (moved for the CoM, the real take's arm direction error
    #                                 rose from 1-2 to 4-13 degrees, measured); 21 of 35 unknowns a frame, a
    #                                 fifth of the banded factorisation's work
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)   # the balance filter's derivatives
    lean_tolerance_m: float = 0.03  # the subject's own CoM this far outside its own feet ...
    lean_seconds: float = 1.0       # ... for this long: it leans on something; that stretch keeps its path
    max_shift_m: float = 0.08       # per horizontal axis: the pelvis carries the shift, and the held feet must reach
    reach_pad_frames: int = 15      # a stretch beyond it, widened by this, keeps its path
    refine_iterations: tuple[int, ...] = (2, 1)   # plan-and-refine rounds (each plans on the last round's result),
    #                                 Gauss-Newton iterations of each: one in the first left a real-take clip's body
    #                                 jerk p99 2.3x the speaker's (2 allowed), a second in the last changed the ZMP
    #                                 outside shares by < 0.005 (real take) and 0.014 (kick) at 1.8x its time
    infeasible_m: float = 0.002     # a plan whose rows miss by more than this is counted as infeasible


@dataclass(frozen=True)
class BalancePlan:
    """The planned correction ``shift (T, 2)`` (m) of the CoM path, the frames it constrains, what it could not meet
    (``worst_violation_m``: the largest ZMP row miss; ``infeasible_frames``), the stretches left unbalanced
    (``lean_frames``: the subject leans; ``reach_frames``: the shift would exceed ``max_shift_m``) and the reasons,
    as text, for every fallback."""

    shift: np.ndarray
    constrained_frames: int
    worst_violation_m: float
    infeasible_frames: int
    lean_frames: int
    reach_frames: int
    fallbacks: tuple[str, ...]


def savgol_operator(frames: int, fps: float, window: int, order: int) -> sparse.csr_matrix:
    """``(T, T)`` the Savitzky-Golay second derivative (1/s^2) exactly as :func:`beat2g1.dynamics.derivatives.
    tangent_derivatives` takes it: frame ``t``'s window starts at ``clip(t - window // 2, 0, T - window)`` (the
    polynomial of the first or last window at the clip's ends); zero for fewer than 3 frames."""
    window = min(window, frames)
    order = min(order, window - 1)
    if frames < 3 or order < 2:
        return sparse.csr_matrix((frames, frames))
    start = np.clip(np.arange(frames) - window // 2, 0, frames - window)
    position = np.arange(frames) - start
    weights = savgol_coefficients(window, order)[2, position] * fps**2          # (T, W)
    columns = start[:, None] + np.arange(window)[None]
    rows = np.repeat(np.arange(frames), window)
    return sparse.csr_matrix((weights.ravel(), (rows, columns.ravel())), shape=(frames, frames))


def lean_mask(subject_margin: np.ndarray, fps: float, spec: BalanceSpec) -> np.ndarray:
    """``(T,)`` the frames of runs where the subject's own CoM margin (m, + inside the hull of its feet) stays below
    ``-lean_tolerance_m`` for at least ``lean_seconds``."""
    outside = np.asarray(subject_margin) < -spec.lean_tolerance_m
    out = np.zeros(outside.shape, dtype=bool)
    for start, stop in zip(*runs(outside), strict=True):
        if stop - start >= spec.lean_seconds * fps:
            out[start:stop] = True
    return out


def cart_table_zmp(com: np.ndarray, D: sparse.csr_matrix, floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(zmp (T, 2), k (T,))``: the cart-table ZMP ``c - k (D c)`` of a CoM path ``com (T, 3)`` (m) with
    ``k = z / (g + D z)`` (s^2), ``z`` the height over ``floor`` and ``D`` :func:`savgol_operator`."""
    height = com[:, 2] - floor
    k = height / (GRAVITY + D @ height)
    return com[:, :2] - k[:, None] * (D @ com[:, :2]), k


def plan_robot_balance(robot: G1, qpos: np.ndarray, stance: np.ndarray, fps: float, spec: BalanceSpec,
                       subject_margin: np.ndarray | None = None, previous: BalancePlan | None = None
                       ) -> tuple[np.ndarray, BalancePlan]:
    """``(com_target (T, 2), plan)`` for the configurations ``qpos (T, 36)`` (the per-frame pass, floor at
    ``z = 0``) with the feet in ``stance (T, 2)``: the robot's CoM, its sole corners and its multibody ZMP (the
    balance filter's, :func:`beat2g1.dynamics.physical_series`), whose difference from the cart-table ZMP (the
    bodies' angular momentum and vertical accelerations: p50 1.3 cm, p95 6 cm on a real BEAT2 clip, measured) is
    kept as a fixed offset of the planned path's ZMP."""
    poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], robot, sole_points=True)
    com = centre_of_mass(robot, poses)
    motion = RobotMotion(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], fps)
    series = physical_series(motion, spec.dynamics, robot, torques=False, poses=poses)
    plan = plan_balance(com, support_corners(robot, poses), stance, 0.0, fps, spec, subject_margin, series.zmp_xy)
    if previous is not None:   # a later round corrects the path the earlier one planned
        plan = replace(plan, shift=plan.shift + previous.shift)
    return com[:, :2] + plan.shift - (previous.shift if previous is not None else 0.0), plan


def plan_balance(com: np.ndarray, corners: np.ndarray, stance: np.ndarray, floor: float, fps: float,
                 spec: BalanceSpec, subject_margin: np.ndarray | None = None,
                 measured_zmp: np.ndarray | None = None) -> BalancePlan:
    """The CoM correction (module docstring) for the robot's CoM ``com (T, 3)`` (m, world), the sole corners
    ``corners (T, 8, 2)`` (left 0-3, right 4-7) with the feet in ``stance (T, 2)``, the floor height (m), the
    subject's own CoM margin ``subject_margin (T,)`` (m) for the lean fallback (None: no fallback), and
    ``measured_zmp (T, 2)``: the multibody ZMP at the current path (m; NaN or None: the cart-table model's there).
    The rows linearise the cart-table model around it: the shift moves the ZMP by ``u - k (D u)``, the rest of the
    multibody ZMP (its difference from the cart-table one) held fixed.

    A first solve over every supported frame finds the stretches whose shift would exceed ``max_shift_m`` (the
    pelvis carries it, and the held feet must stay within the legs' reach); those stretches, widened by
    ``reach_pad_frames``, keep their path and the programme is solved again without them."""
    frames = len(com)
    lean = lean_mask(subject_margin, fps, spec) if subject_margin is not None else np.zeros(frames, dtype=bool)
    supported = stance.any(axis=1) & ~lean
    # The first and last half-windows' accelerations are extrapolations (the end windows' polynomials): a ZMP row
    # there is met by a jolt of the whole body on the clip's last frames (a torque peak of 1.7x, measured).
    edge = spec.dynamics.window_frames // 2
    supported[:edge], supported[max(frames - edge, 0):] = False, False
    fallbacks = []
    if lean.any():
        fallbacks.append(f"{int(lean.sum())} frames where the subject's own centre of mass stays more than "
                         f"{100 * spec.lean_tolerance_m:.0f} cm outside the hull of its feet for over "
                         f"{spec.lean_seconds:g} s (it leans on something): their path is kept")
    D = savgol_operator(frames, fps, spec.dynamics.window_frames, spec.dynamics.polynomial_order)
    zmp, k = cart_table_zmp(com, D, floor)
    if measured_zmp is not None:
        zmp = np.where(np.isfinite(measured_zmp), measured_zmp, zmp)
    normals, offsets = support_halfplanes(corners, np.repeat(stance, 4, axis=1), SOLE_PAIRS)   # (T, R, 2), (T, R)
    shift, zmp_miss, frame = _solve(com, zmp, k, D, normals, offsets, supported, spec)
    far = np.abs(shift).max(axis=1) > spec.max_shift_m
    if far.any():
        reach = binary_dilation(far, iterations=spec.reach_pad_frames)
        fallbacks.append(f"{int(reach.sum())} frames where the centre of mass would have to move "
                         f"{100 * np.abs(shift).max():.0f} cm (more than {100 * spec.max_shift_m:.0f}: a foot the plan "
                         "lifts still bears the subject's weight): their path is kept")
        supported &= ~reach
        shift, zmp_miss, frame = _solve(com, zmp, k, D, normals, offsets, supported, spec)
    else:
        reach = far
    worst = float(zmp_miss.max(initial=0.0))
    infeasible = np.unique(frame[zmp_miss > spec.infeasible_m])
    if infeasible.size:
        fallbacks.append(f"{infeasible.size} frames where the ZMP path cannot stay inside the feet (worst "
                         f"{1000 * worst:.0f} mm outside): a lift or landing too quick to shift the weight")
    return BalancePlan(shift, int(supported.sum()), worst, int(infeasible.size), int(lean.sum()), int(reach.sum()),
                       tuple(fallbacks))


def _solve(com: np.ndarray, zmp: np.ndarray, k: np.ndarray, D: sparse.csr_matrix, normals: np.ndarray,
           offsets: np.ndarray, supported: np.ndarray, spec: BalanceSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The programme of the module docstring on the ``supported`` frames: the shift ``(T, 2)``, the ZMP rows'
    misses (m, >= 0) and their frames."""
    frames = len(com)
    tt, rr = np.nonzero(supported[:, None] & np.isfinite(offsets))
    if not tt.size:
        return np.zeros((frames, 2)), np.zeros(0), tt
    n = normals[tt, rr]                                                                       # (R, 2)
    # The ZMP rows n . (u_t - k_t (D u)_t) <= bound over the unknowns u = (u_0x, u_0y, u_1x, ...), frame-major so
    # that the normal equations are banded: a row couples frames at most window - 1 apart.
    operator = sparse.csr_matrix((np.ones(tt.size), (np.arange(tt.size), tt)), shape=(tt.size, frames)) @ (
        sparse.identity(frames) - sparse.diags(k) @ D)
    A = sum(sparse.diags(n[:, axis]) @ operator @ sparse.csr_matrix(
        (np.ones(frames), (np.arange(frames), 2 * np.arange(frames) + axis)), shape=(frames, 2 * frames))
        for axis in (0, 1)).tocsr()                                                            # (R, 2T)
    bound = offsets[tt, rr] - spec.zmp_margin_m - np.einsum("ri,ri->r", n, zmp[tt])
    second = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(max(frames - 2, 0), frames))
    H0 = sparse.kron(sparse.identity(frames) + spec.smoothness * (second.T @ second), sparse.identity(2)).tocsr()
    width = 2 * max(spec.dynamics.window_frames, 3) - 1                                      # half-bandwidth

    def merit(x: np.ndarray) -> float:
        return 0.5 * float(x @ (H0 @ x)) + 0.5 * spec.penalty * float(np.sum(np.maximum(A @ x - bound, 0.0) ** 2))

    # Semi-smooth Newton on the penalised objective: the rows violated at u are the active set of the next
    # quadratic model; a backtracking line search on the penalised objective makes every step a descent.
    u = np.zeros(2 * frames)
    value, active = merit(u), None
    for _ in range(spec.iterations):
        now = A @ u - bound > 0.0
        if active is not None and (now == active).all():
            break
        active = now
        Aa = A[active]
        step = _solve_banded(H0 + spec.penalty * (Aa.T @ Aa), spec.penalty * (Aa.T @ bound[active]), width) - u
        scale, trial = 1.0, value
        while scale > 1e-4:
            trial = merit(u + scale * step)
            if trial <= value:
                break
            scale *= 0.5
        u, value = u + scale * step, min(value, trial)
    miss = np.maximum(A @ u - bound, 0.0)
    return u.reshape(frames, 2), miss, tt


def _solve_banded(matrix: sparse.spmatrix, rhs: np.ndarray, width: int) -> np.ndarray:
    """``matrix^-1 rhs`` for a symmetric positive definite sparse ``matrix`` of half-bandwidth ``width``, by LAPACK's
    banded Cholesky (lower band storage ``ab[k, j] = M[j + k, j]``)."""
    size = matrix.shape[0]
    band = np.zeros((width + 1, size))
    diagonals = matrix.todia()
    for offset, values in zip(diagonals.offsets, diagonals.data, strict=True):
        if -width <= offset <= 0:   # dia_matrix keeps M[j - offset, j] at column j
            band[-offset] += values
    return solveh_banded(band, rhs, lower=True, check_finite=False)
