"""Batched SMPL-X joint forward kinematics (positions and world rotations of the 55 skeleton joints).

Math (smplx.md §3; the same as ``smplx.lbs.batch_rigid_transform``).  With rest joints ``J`` (55, 3) for the
clip's betas, local axis-angle rotations ``R_i = R(pose_i)`` (joint 0 = ``global_orient``) and root
translation ``trans``, all in the native **Y-up** model frame:

    G_0 = R_0                        p_0 = J_0 + trans
    G_i = G_parent(i) R_i            p_i = p_parent(i) + G_parent(i) (J_i - J_parent(i))

so the global orientation pivots about the rest pelvis ``J_0``, not about the origin.  ``G_i`` has the joint's
axes as world-frame columns (``p_world = G_i p_local``); positions are metres.

Y-up -> Z-up ("option B" of smplx.md §5): FK runs in the native frame and the outputs are rotated,
``p' = R p``, ``G' = R G`` with ``R`` = :data:`Y_UP_TO_Z_UP` (+90 deg about x: y -> z, z -> -y; it only permutes
rows and flips a sign, so it is exact).  Because every ``p_i``, ``G_i`` is built from ``p_0``, ``G_0`` by
``G_p R_i`` and ``p_p + G_p o_i``, rotating the root rotates everything, so only the root is rotated.  Do
**not** rotate ``global_orient`` and ``trans`` naively instead (``R R_0`` with ``R trans``): since
``global_orient`` pivots about ``J_0``, that misplaces every joint by ``(I - R) J_0`` (0.5 m for SMPL-X's
``J_0 ~ (0, -0.35, 0)``); option A, ``trans' = R (trans + J_0) - J_0``, would be right.

Facing: the canonical SMPL-X body (zero pose) faces +z with its left at +x in the Y-up frame; after conversion
it faces **-y**, its left is still **+x** and up is +z.  (The G1 faces +x: a yaw is still needed, smplx.md §5.)

Axis-angle -> rotation.  For ``v = theta n`` the unit quaternion is ``(cos(theta/2), sin(theta/2) n)``; with the
quarter-angle tangent ``t = tan(theta/4)`` (numpy's float64 ``tan`` is SIMD, ~1.5 ns/element, while
``sin``/``cos`` are ~13 ns):

    cos(theta/2) = (1 - t^2)/(1 + t^2) = k - 1,   sin(theta/2)/theta = t k / theta,   k = 2/(1 + t^2)

``t/theta -> 1/4`` as ``theta -> 0``; ``theta`` is clamped to >= 1e-300, so ``theta = 0`` gives exactly the
identity (no NaN) and tiny angles ``(1, v/2)``; ``t <= 1`` for ``theta <= pi``, so it is well conditioned.  The
matrix is the usual ``R = I + 2w[q]x + 2[q]x^2`` of the unit quaternion.  Agrees with
``scipy.spatial.transform.Rotation.from_rotvec`` to ~1e-15.

Speed: frames are stored last and processed in chunks of :data:`CHUNK_FRAMES`, so every step is a numpy call on
contiguous runs of frames, with no per-frame Python loop.  The local quaternions of all 55 joints come from
one pass of 1-D ufunc calls; the world quaternions ``q_i = q_parent(i) q_i^local`` are composed group by group
(:data:`_GROUPS`: the tree splits into 13 groups whose joints *and* parents are evenly strided index ranges,
e.g. the second phalanges 26, 29, ..., 53 of both hands with parents 25, 28, ..., 52, so each group is a
handful of calls on strided views, no gathers); all world quaternions are then turned into the output
matrices at once, and the positions are accumulated group by group.  Quaternion composition (16 mul + 12 add)
is cheaper than a 3x3 product (27 + 18).  Outputs are transposed views of the frame-last storage; pass an
earlier result as ``out`` to overwrite its storage instead of allocating (the page faults of 5.3 kB of fresh
memory per frame add some 10-30 % for long inputs).  ``perf/smplx_fk.py`` measures it: ~250,000-350,000
frames/s on one core of the development machine, ~200x the naive per-frame loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.smplx.skeleton import NUM_JOINTS, PARENTS

#: +90 deg about x: maps y -> z and z -> -y (BEAT2 / SMPL-X Y-up -> MuJoCo / G1 / AMASS Z-up).
Y_UP_TO_Z_UP: np.ndarray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
Y_UP_TO_Z_UP.setflags(write=False)

#: Frames per chunk: larger chunks amortise numpy's per-call overhead (~1 us for these strided views); the
#: scratch is 4.9 kB per frame (20 MB).  Measured in perf/smplx_fk.py.
CHUNK_FRAMES = 4096
#: Sub-block of frames for the (strided) input transpose, so that it stays in cache.
_TRANSPOSE_BLOCK = 128
_THETA_MIN = 1e-300

#: The tree as (children, parents) index groups in evaluation order; every parent is computed in an earlier
#: group.  ``parents`` is a slice aligned with ``children`` or a one-joint slice that broadcasts.
_GROUPS: tuple[tuple[slice, slice], ...] = (
    (slice(1, 4), slice(0, 1)),          # hips, spine1 <- pelvis
    (slice(4, 7), slice(1, 4)),          # knees, spine2
    (slice(7, 10), slice(4, 7)),         # ankles, spine3
    (slice(10, 12), slice(7, 9)),        # toe bases <- ankles
    (slice(12, 15), slice(9, 10)),       # neck, collars <- spine3
    (slice(15, 18), slice(12, 15)),      # head <- neck, shoulders <- collars
    (slice(18, 20), slice(16, 18)),      # elbows
    (slice(20, 22), slice(18, 20)),      # wrists
    (slice(22, 25), slice(15, 16)),      # jaw, eyes <- head
    (slice(25, 40, 3), slice(20, 21)),   # left finger1 <- left wrist
    (slice(40, 55, 3), slice(21, 22)),   # right finger1 <- right wrist
    (slice(26, 55, 3), slice(25, 54, 3)),  # finger2 <- finger1, both hands
    (slice(27, 55, 3), slice(26, 55, 3)),  # finger3 <- finger2
)


def _check_groups() -> int:
    done, widest = {0}, 1
    for children, parents in _GROUPS:
        kids, pars = range(NUM_JOINTS)[children], range(NUM_JOINTS)[parents]
        assert len(pars) in (1, len(kids)) and set(pars) <= done and not set(kids) & done
        assert all(PARENTS[k] == (pars[0] if len(pars) == 1 else p) for k, p in zip(kids, pars, strict=False))
        done |= set(kids)
        widest = max(widest, len(kids))
    assert done == set(range(NUM_JOINTS))
    return widest


_WIDEST_GROUP = _check_groups()


@dataclass(frozen=True)
class JointPoses:
    """World poses of the 55 SMPL-X skeleton joints over ``T`` frames.

    The arrays are transposed views of frame-last storage; ``np.ascontiguousarray`` them if a C-ordered copy
    is needed.

    Attributes:
        positions: ``(T, 55, 3)`` joint positions in metres.
        rotations: ``(T, 55, 3, 3)`` world rotation ``G_i`` of each joint frame (joint axes as columns).
        z_up: ``True`` if converted to the Z-up frame with :data:`Y_UP_TO_Z_UP` (body faces -y, left +x),
            ``False`` for the native SMPL-X / BEAT2 Y-up frame (faces +z, left +x).
    """

    positions: np.ndarray
    rotations: np.ndarray
    z_up: bool

    @property
    def num_frames(self) -> int:
        """``T``."""
        return self.positions.shape[0]


def _axis_angle_to_quaternion(x, y, z, out: np.ndarray, s: np.ndarray) -> None:
    """Axis-angle components (any equal shape S) -> unit quaternion ``out`` (4, *S) = (w, x, y, z).

    ``s`` is (2, *S) scratch.  Quarter-angle tangent formulation, see the module docstring.
    """
    theta = np.multiply(x, x, out=s[0])
    theta += np.multiply(y, y, out=s[1])
    theta += np.multiply(z, z, out=s[1])
    np.sqrt(theta, out=theta)
    np.maximum(theta, _THETA_MIN, out=theta)
    t = np.multiply(theta, 0.25, out=s[1])
    np.tan(t, out=t)                                    # t = tan(theta/4)
    k = np.multiply(t, t, out=out[0])
    k += 1.0
    np.divide(2.0, k, out=k)                            # k = 2/(1 + t^2)
    t *= k                                              # sin(theta/2)
    t /= theta                                          # sin(theta/2)/theta
    k -= 1.0                                            # w = cos(theta/2) (in out[0])
    np.multiply(x, t, out=out[1])
    np.multiply(y, t, out=out[2])
    np.multiply(z, t, out=out[3])


def _quaternion_to_matrix(q: np.ndarray, out, s: np.ndarray) -> None:
    """Unit quaternions ``q`` (4, *S) -> matrices ``out`` (3, 3, *S); ``s`` is (4, *S) scratch.

    ``out`` is anything whose ``out[r][c]`` is a writable (*S) view (an array, or a tuple of row views).

    ``R = I + 2w[q]x + 2[q]x^2`` written out (``R00 = 1 - 2(y^2 + z^2)``, ``R01 = 2(xy - wz)``, ...).
    """
    w, x, y, z = q
    x2, y2, z2, tmp = s
    np.add(x, x, out=x2)
    np.add(y, y, out=y2)
    np.add(z, z, out=z2)
    np.multiply(x, y2, out=tmp)                         # 2xy
    np.multiply(w, z2, out=out[0][0])                   # 2wz (out[0][0] as scratch)
    np.subtract(tmp, out[0][0], out=out[0][1])
    np.add(tmp, out[0][0], out=out[1][0])
    np.multiply(x, z2, out=tmp)                         # 2xz
    np.multiply(w, y2, out=out[0][0])                   # 2wy
    np.add(tmp, out[0][0], out=out[0][2])
    np.subtract(tmp, out[0][0], out=out[2][0])
    np.multiply(y, z2, out=tmp)                         # 2yz
    np.multiply(w, x2, out=out[0][0])                   # 2wx
    np.subtract(tmp, out[0][0], out=out[1][2])
    np.add(tmp, out[0][0], out=out[2][1])
    x2 *= x                                             # 2x^2
    y2 *= y                                             # 2y^2
    z2 *= z                                             # 2z^2
    np.subtract(1.0, np.add(y2, z2, out=tmp), out=out[0][0])
    np.subtract(1.0, np.add(x2, z2, out=tmp), out=out[1][1])
    np.subtract(1.0, np.add(x2, y2, out=tmp), out=out[2][2])


def axis_angle_to_matrix(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle vectors ``(..., 3)`` (rad; direction = axis, norm = angle) -> rotation matrices ``(..., 3, 3)``.

    Half-angle tangent formulation (module docstring): exact identity at zero, ~1e-15 from scipy.

    Raises:
        ValueError: the last axis is not 3.
    """
    aa = np.asarray(axis_angle, dtype=np.float64)
    if aa.ndim == 0 or aa.shape[-1] != 3:
        raise ValueError(f"axis_angle: expected shape (..., 3), got {aa.shape}")
    flat = np.ascontiguousarray(aa.reshape(-1, 3).T)
    n = flat.shape[1]
    quat, out, s = np.empty((4, n)), np.empty((3, 3, n)), np.empty((4, n))
    _axis_angle_to_quaternion(flat[0], flat[1], flat[2], quat, s)
    _quaternion_to_matrix(quat, out, s)
    return np.moveaxis(out, -1, 0).reshape(*aa.shape[:-1], 3, 3)


def _as_rest_joints(rest_joints: object) -> np.ndarray:
    if np.shape(rest_joints) != (NUM_JOINTS, 3):
        raise ValueError(
            f"rest_joints: expected shape ({NUM_JOINTS}, 3) (from beat2g1.smplx.rest_joints), "
            f"got {np.shape(rest_joints)}"
        )
    return as_frames("rest_joints", rest_joints, 3)


def _as_poses(poses: object) -> np.ndarray:
    if np.ndim(poses) == 3:
        return as_frames("poses", poses, (NUM_JOINTS, 3)).reshape(-1, 3 * NUM_JOINTS)
    return as_frames("poses", poses, 3 * NUM_JOINTS)


class _Scratch:
    """Chunk buffers, allocated once per call, so the hot loop allocates nothing.

    ``aa`` (3, 55, n) axis-angle, component-major; ``local`` and ``world`` (4, 55, n) quaternions.  The
    local-quaternion pass borrows ``world[:2]`` as scratch and the matrix pass borrows ``local``.
    """

    def __init__(self, n: int):
        self._aa, self._local = np.empty(3 * NUM_JOINTS * n), np.empty(4 * NUM_JOINTS * n)
        self._world, self._tmp = np.empty(4 * NUM_JOINTS * n), np.empty(_WIDEST_GROUP * 3 * n)
        self.view(n)

    def view(self, n: int) -> _Scratch:
        """C-contiguous ``n``-frame views (prefixes of flat buffers): the chunk code reshapes them, and a
        reshape of a non-contiguous slice would silently write into a copy."""
        self.aa = self._aa[:3 * NUM_JOINTS * n].reshape(3, NUM_JOINTS, n)
        self.local = self._local[:4 * NUM_JOINTS * n].reshape(4, NUM_JOINTS, n)
        self.world = self._world[:4 * NUM_JOINTS * n].reshape(4, NUM_JOINTS, n)
        self.tmp = self._tmp[:_WIDEST_GROUP * 3 * n].reshape(_WIDEST_GROUP, 3, n)
        return self


def _storage(frames: int, out: JointPoses | None) -> tuple[np.ndarray, np.ndarray]:
    if out is None:
        return np.empty((NUM_JOINTS, 3, frames)), np.empty((NUM_JOINTS, 3, 3, frames))
    positions, rotations = out.positions.transpose(1, 2, 0), out.rotations.transpose(1, 2, 3, 0)
    if (positions.shape != (NUM_JOINTS, 3, frames) or not positions.flags.c_contiguous
            or rotations.shape != (NUM_JOINTS, 3, 3, frames) or not rotations.flags.c_contiguous):
        raise ValueError(
            f"out: expected a JointPoses returned by an earlier joint_fk call with T = {frames}, "
            f"got positions of shape {out.positions.shape}; pass out=None to allocate"
        )
    return positions, rotations


def joint_fk(
    rest_joints: np.ndarray,
    poses: np.ndarray,
    trans: np.ndarray,
    z_up: bool = True,
    out: JointPoses | None = None,
) -> JointPoses:
    """World positions and rotations of the 55 SMPL-X skeleton joints for ``T`` frames (see module docstring).

    Args:
        rest_joints: ``(55, 3)`` rest (T-pose) joints in metres, model frame, from
            :func:`beat2g1.smplx.rest_joints` for this clip's betas (computed once per take).
        poses: ``(T, 165)`` (or ``(T, 55, 3)``) axis-angle in rad, 55 joints x 3, each local to its parent,
            joint 0 = global orient (BEAT2 ``poses``; float32 is accepted and cast).
        trans: ``(T, 3)`` root translation in metres (BEAT2 ``trans``, Y-up).
        z_up: rotate the result into the Z-up frame with :data:`Y_UP_TO_Z_UP` (body faces -y, left +x);
            ``False`` keeps the native Y-up frame (faces +z, left +x).
        out: a result of an earlier call with the same ``T``, whose storage is overwritten (and returned)
            instead of allocating new arrays.

    Raises:
        ValueError: a wrong shape, NaN/inf, mismatched frame counts, or an ``out`` that does not fit; the
            message names the argument.
    """
    rest = _as_rest_joints(rest_joints)
    pose = _as_poses(poses)
    frames = pose.shape[0]
    root = as_frames("trans", trans, 3, frames) + rest[0]
    if z_up:
        root = root @ Y_UP_TO_Z_UP.T
    positions, rotations = _storage(frames, out)
    offsets = np.zeros((NUM_JOINTS, 3))
    offsets[1:] = rest[1:] - rest[PARENTS[1:]]
    scratch = _Scratch(min(CHUNK_FRAMES, frames))
    for start in range(0, frames, CHUNK_FRAMES):
        chunk = slice(start, min(start + CHUNK_FRAMES, frames))
        _chunk(pose[chunk], root[chunk], offsets, bool(z_up), positions[..., chunk], rotations[..., chunk],
               scratch.view(chunk.stop - chunk.start))
    return JointPoses(positions=positions.transpose(2, 0, 1), rotations=rotations.transpose(3, 0, 1, 2),
                      z_up=bool(z_up))


def _compose(a: np.ndarray, b: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """Quaternion products ``out = a b`` on component-major (4, k, n) views; ``a`` may broadcast (4, 1, n)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    for row, terms in enumerate((
        ((aw, bw, 1), (ax, bx, -1), (ay, by, -1), (az, bz, -1)),
        ((aw, bx, 1), (ax, bw, 1), (ay, bz, 1), (az, by, -1)),
        ((aw, by, 1), (ax, bz, -1), (ay, bw, 1), (az, bx, 1)),
        ((aw, bz, 1), (ax, by, 1), (ay, bx, -1), (az, bw, 1)),
    )):
        target = out[row]
        np.multiply(terms[0][0], terms[0][1], out=target)
        for left, right, sign in terms[1:]:
            np.multiply(left, right, out=tmp)
            (np.add if sign > 0 else np.subtract)(target, tmp, out=target)


def _chunk(pose, root, offsets, z_up, P, G, s: _Scratch) -> None:
    """FK for one chunk of ``n`` frames: ``pose`` (n, 165), ``root`` (n, 3) = p_0 -> P (55, 3, n), G (55, 3, 3, n)."""
    n = pose.shape[0]
    joints_first = pose.reshape(n, NUM_JOINTS, 3)
    for b in range(0, n, _TRANSPOSE_BLOCK):  # blocked transpose (n, 55, 3) -> (3, 55, n)
        s.aa[..., b:b + _TRANSPOSE_BLOCK] = joints_first[b:b + _TRANSPOSE_BLOCK].transpose(2, 1, 0)
    aa, local, world = s.aa.reshape(3, -1), s.local.reshape(4, -1), s.world
    _axis_angle_to_quaternion(aa[0], aa[1], aa[2], local, world.reshape(4, -1)[:2])
    world[:, 0] = s.local[:, 0]
    for children, parents in _GROUPS:  # q_i = q_parent(i) q_i^local
        k = len(range(NUM_JOINTS)[children])
        _compose(world[:, parents], s.local[:, children], world[:, children], s.tmp[:k, 0])
    rows = G.transpose(1, 2, 0, 3)  # rows[r][c] is G[:, r, c], (55, n)
    if z_up:  # G' = R G has rows (r0, -r2, r1): write Y-up rows 0, 1, 2 to output rows 0, 2, 1, negate row 1
        _quaternion_to_matrix(world, (rows[0], rows[2], rows[1]), s.local)
        np.negative(rows[1], out=rows[1])
    else:
        _quaternion_to_matrix(world, rows, s.local)
    P[0] = root.T
    for children, parents in _GROUPS:  # p_i = p_p + G_p o_i = p_p + sum_c G_p[:, :, c] o_i[c]
        k = len(range(NUM_JOINTS)[children])
        Gp, o, target, tmp = G[parents], offsets[children], P[children], s.tmp[:k]
        np.multiply(Gp[:, :, 0], o[:, None, 0, None], out=target)
        for c in (1, 2):
            np.multiply(Gp[:, :, c], o[:, None, c, None], out=tmp)
            target += tmp
        target += P[parents]
