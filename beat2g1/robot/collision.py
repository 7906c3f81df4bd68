"""The G1's collision model: convex hulls of its link meshes, the link pairs that are checked, and hull distances.

One definition shared by the self-collision filter (:mod:`filters.self_collision`, which adds culling and
python-fcl's GJK for its verdicts) and the retargeter (:mod:`beat2g1.retarget`, which keeps every checked pair
it protects a margin apart), so a clip retargeted clear of collisions is clear under the filter's geometry.

Geometry
--------
Every mesh geom of the MJCF (35 STL meshes on 30 bodies: the torso carries torso, logo and head meshes, each
``wrist_yaw_link`` its rubber hand) is loaded with trimesh and placed in its body frame with the geom pose
**as authored in the MJCF** (``mujoco.MjSpec``: ``geom.pos``, ``geom.quat``, ``mesh.scale``): MuJoCo's
compiler re-centres mesh vertices on their inertial frame and moves the compiled geom pose to compensate, so
raw STL vertices placed with the compiled pose would be wrong by centimetres.  Each link mesh stands for its
convex hull (:attr:`LinkMesh.hull_vertices`).

Distances
---------
:func:`hull_model` is a copy of the robot model whose mesh geoms are collidable, so that MuJoCo builds their
hull graphs; ``mujoco.mj_geomDistance`` on it gives the signed distance of two hulls (negative: the
penetration depth, by MuJoCo's GJK/EPA on the hulls) and its witness points, about 6 us a pair.
:class:`HullDistances` evaluates it for given (frame, mesh pair) rows of body poses, and bounds it from below
for culling: by each hull's bounding sphere, and more tightly by ``COVER_SPHERES`` spheres that cover the hull slab
by slab along its principal axis (each slab's sphere holds the hull's vertices in the slab and the points where
hull edges cross the slab's planes, the extreme points of the convex hull-slab intersection, so it holds that
intersection).

Pairs
-----
All pairs of the 30 bodies except parent-child pairs (their meshes overlap at the joint) and, with the default
policy, link pairs whose hulls already touch in the standing pose (measured: left/right knee-ankle_roll and
waist_yaw-torso), because a structural overlap is not a defect: 435 - 29 - 3 = 403 link pairs, 544 mesh pairs.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from beat2g1.errors import ConfigurationError
from beat2g1.robot.asset import RobotAssetError
from beat2g1.robot.g1 import G1
from beat2g1.robot.kinematics import BodyPoses, fk
from beat2g1.rotations import quat_wxyz_to_matrix

PAIR_POLICIES = ("exclude_parent_child_and_standing_contacts", "exclude_parent_child")
#: Spheres covering each hull for the tighter distance bound (:meth:`HullDistances.cover_gaps`).
COVER_SPHERES = 5


@dataclass(frozen=True, eq=False)
class LinkMesh:
    """One mesh geom of the MJCF, in its body's frame.

    Attributes:
        name: the MJCF mesh name (e.g. ``"left_rubber_hand"``).
        body: index of the carrying body in :attr:`G1.body_names`.
        geom: index of the geom in the compiled MuJoCo model.
        path: the STL file.
        vertices, faces: ``(V, 3)`` metres in the body frame, ``(F, 3)`` vertex indices.
        hull_vertices, hull_faces: the convex hull of ``vertices``.
    """

    name: str
    body: int
    geom: int
    path: Path
    vertices: np.ndarray
    faces: np.ndarray
    hull_vertices: np.ndarray
    hull_faces: np.ndarray


@functools.lru_cache(maxsize=4)
def link_meshes(robot: G1) -> tuple[LinkMesh, ...]:
    """Load every mesh geom of ``robot``'s MJCF, placed with its authored geom pose (module docstring).

    Raises:
        RobotAssetError: an STL file is missing or empty, or the MJCF uses a mesh/geom feature this
            loader does not reproduce (mesh ``refpos``/``refquat``, non-quaternion geom orientation).
    """
    path = robot.asset.mjcf_path
    spec = mujoco.MjSpec.from_file(str(path))
    meshdir = Path(spec.meshdir or "")
    meshdir = meshdir if meshdir.is_absolute() else path.parent / meshdir
    meshes = {mesh.name: mesh for mesh in spec.meshes}
    model = robot.model
    compiled = iter(g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH)
    loaded = []
    for geom in spec.geoms:
        if geom.type != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mesh = meshes[geom.meshname]
        geom_id = next(compiled, -1)
        if geom_id < 0 or model.mesh(model.geom_dataid[geom_id]).name != mesh.name:
            raise RobotAssetError(f"{path}: mesh geoms of the MJCF and of the compiled model differ at {mesh.name!r}")
        where = f"{path}: mesh {mesh.name!r}"
        if np.any(np.asarray(mesh.refpos) != 0.0) or np.any(np.asarray(mesh.refquat) != [1.0, 0.0, 0.0, 0.0]):
            raise RobotAssetError(f"{where}: refpos/refquat are not supported by the collision model")
        if geom.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
            raise RobotAssetError(f"{where}: geom orientation given as {geom.alt.type.name}; expected a quat")
        stl = Path(mesh.file) if Path(mesh.file).is_absolute() else meshdir / mesh.file
        if not stl.is_file():
            raise RobotAssetError(f"{where}: file {stl} does not exist; reinstall the robot asset")
        surface = trimesh.load(stl, force="mesh")
        if len(surface.vertices) < 4:
            raise RobotAssetError(f"{where}: {stl} has {len(surface.vertices)} vertices; expected a closed surface")
        quat = np.asarray(geom.quat, dtype=np.float64)
        rotation = quat_wxyz_to_matrix(quat / np.linalg.norm(quat))
        vertices = (np.asarray(surface.vertices) * np.asarray(mesh.scale)) @ rotation.T + np.asarray(geom.pos)
        faces = np.asarray(surface.faces, dtype=np.int64)
        hull = trimesh.Trimesh(vertices, faces, process=False).convex_hull
        body = robot.body_index(geom.parent.name)
        arrays = (vertices, faces, np.asarray(hull.vertices, dtype=np.float64), np.asarray(hull.faces, np.int64))
        for array in arrays:
            array.setflags(write=False)
        loaded.append(LinkMesh(mesh.name, body, geom_id, stl, *arrays))
    if not loaded:
        raise RobotAssetError(f"{path}: no mesh geoms; the collision model needs the link meshes")
    return tuple(loaded)


@functools.lru_cache(maxsize=4)
def hull_model(robot: G1) -> mujoco.MjModel:
    """A copy of the robot model whose mesh geoms are collidable, so that MuJoCo builds their hull graphs."""
    spec = mujoco.MjSpec.from_file(str(robot.asset.mjcf_path))
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            geom.contype, geom.conaffinity = 1, 1
    model = spec.compile()
    if model.ngeom != robot.model.ngeom:
        raise RobotAssetError(f"{robot.asset.mjcf_path}: recompiling with collidable meshes changed the geoms")
    return model


class HullDistances:
    """Signed hull distances of mesh pairs at given body poses (``mj_geomDistance`` on :func:`hull_model`).

    Holds a MuJoCo ``MjData``: one instance per thread.
    """

    def __init__(self, robot: G1):
        self.robot, self.meshes = robot, link_meshes(robot)
        self.model = hull_model(robot)
        self.data = mujoco.MjData(self.model)
        self.mesh_body = np.array([mesh.body for mesh in self.meshes])
        self.mesh_geom = np.array([mesh.geom for mesh in self.meshes])
        self.geom_offset = self.model.geom_pos[self.mesh_geom].copy()
        self.geom_rotation = quat_wxyz_to_matrix(self.model.geom_quat[self.mesh_geom])
        # Bounding spheres of the hulls in their body frames (centre of the bounding box), for culling.
        centres = [0.5 * (m.hull_vertices.min(axis=0) + m.hull_vertices.max(axis=0)) for m in self.meshes]
        self.sphere_centre = np.array(centres)
        self.sphere_radius = np.array([np.linalg.norm(m.hull_vertices - c, axis=1).max()
                                       for m, c in zip(self.meshes, centres, strict=True)])
        covers = [_covering_spheres(m.hull_vertices, m.hull_faces, COVER_SPHERES) for m in self.meshes]
        self.cover_centre = np.array([c for c, _ in covers])                 # (M, S, 3) body frame
        self.cover_radius = np.array([r for _, r in covers])                 # (M, S)

    def sphere_gaps(self, positions: np.ndarray, rotations: np.ndarray, mesh_pairs: np.ndarray,
                    rowwise: bool = False) -> np.ndarray:
        """``(T, M)`` lower bounds (m) of the hull distances of ``mesh_pairs (M, 2)``: centre distance of their
        bounding spheres minus both radii, for body ``positions (T, B, 3)`` and ``rotations (T, B, 3, 3)``; with
        ``rowwise``, ``(T,)``: pair ``t`` on pose ``t``."""
        a, b = mesh_pairs[:, 0], mesh_pairs[:, 1]
        radii = self.sphere_radius[a] + self.sphere_radius[b]
        if rowwise:
            rows = np.arange(len(mesh_pairs))
            ends = [positions[rows, self.mesh_body[m]] + np.einsum("nij,nj->ni", rotations[rows, self.mesh_body[m]],
                                                                  self.sphere_centre[m]) for m in (a, b)]
            return np.linalg.norm(ends[0] - ends[1], axis=-1) - radii
        body = self.mesh_body
        centre = positions[:, body] + np.einsum("tgij,gj->tgi", rotations[:, body], self.sphere_centre)
        return np.linalg.norm(centre[:, a] - centre[:, b], axis=-1) - radii

    def cover_gaps(self, positions: np.ndarray, rotations: np.ndarray, mesh_pairs: np.ndarray) -> np.ndarray:
        """``(n,)`` lower bounds (m) of the hull distances of rows ``mesh_pairs (n, 2)`` at body ``positions
        (n, B, 3)`` / ``rotations (n, B, 3, 3)`` (one pose per row) by the covering spheres: the smallest centre
        distance of a sphere of one hull and one of the other less their radii (module docstring)."""
        rows = np.arange(len(mesh_pairs))
        centres = []
        for side in (0, 1):
            mesh = mesh_pairs[:, side]
            body = self.mesh_body[mesh]
            centres.append(positions[rows, body][:, None] + np.einsum("nij,nsj->nsi", rotations[rows, body],
                                                                      self.cover_centre[mesh]))
        gap = np.linalg.norm(centres[0][:, :, None] - centres[1][:, None], axis=-1)            # (n, S, S)
        gap -= self.cover_radius[mesh_pairs[:, 0]][:, :, None] + self.cover_radius[mesh_pairs[:, 1]][:, None]
        return gap.min(axis=(1, 2))

    def signed(self, positions: np.ndarray, rotations: np.ndarray, mesh_pairs: np.ndarray,
               distmax: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances ``(n,)`` (m, < 0 penetrating, clamped at ``distmax``) and witness points ``(n, 2, 3)``
        (on the first and second hull, world frame) of rows ``mesh_pairs (n, 2)`` at body ``positions (n, B, 3)``
        / ``rotations (n, B, 3, 3)`` (one pose per row).  The normal that increases the distance, pointing
        from the first hull to the second, is ``(to - from) / distance``."""
        count = len(mesh_pairs)
        distance, witness = np.empty(count), np.zeros((count, 2, 3))
        if not count:
            return distance, witness
        body = self.mesh_body[mesh_pairs]                                    # (n, 2)
        rows = np.arange(count)[:, None]
        rot = rotations[rows, body]                                          # (n, 2, 3, 3)
        pos = positions[rows, body]
        geom_pos = pos + np.einsum("nkij,nkj->nki", rot, self.geom_offset[mesh_pairs])
        geom_mat = np.matmul(rot, self.geom_rotation[mesh_pairs]).reshape(count, 2, 9)
        geoms = self.mesh_geom[mesh_pairs]
        model, data = self.model, self.data
        fromto = np.empty(6)
        for k, (g1, g2) in enumerate(geoms.tolist()):
            data.geom_xpos[g1], data.geom_xmat[g1] = geom_pos[k, 0], geom_mat[k, 0]
            data.geom_xpos[g2], data.geom_xmat[g2] = geom_pos[k, 1], geom_mat[k, 1]
            distance[k] = mujoco.mj_geomDistance(model, data, g1, g2, distmax, fromto)
            witness[k] = fromto.reshape(2, 3)
        return distance, witness

    def depths(self, poses: BodyPoses, frames: np.ndarray, mesh_pairs: np.ndarray) -> np.ndarray:
        """Penetration depths (m, >= 0) of ``mesh_pairs (n, 2)`` at ``frames (n,)``; touching pairs give 0."""
        if not len(frames):
            return np.zeros(0)
        distance, _ = self.signed(poses.positions[frames], poses.rotations[frames], mesh_pairs, 0.0)
        return np.maximum(0.0, -distance)


def _covering_spheres(vertices: np.ndarray, faces: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` spheres (centres ``(count, 3)``, radii ``(count,)``) covering the convex hull of ``vertices``
    (faces ``faces``) slab by slab along its principal axis (module docstring)."""
    centred = vertices - vertices.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    along = vertices @ axis
    cuts = np.linspace(along.min(), along.max(), count + 1)
    edges = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1), axis=0)
    u, v = edges[:, 0], edges[:, 1]
    centres, radii = [], []
    for low, high in zip(cuts[:-1], cuts[1:], strict=True):
        points = [vertices[(along >= low) & (along <= high)]]
        for plane in (low, high):
            crossing = (along[u] - plane) * (along[v] - plane) < 0.0
            share = (plane - along[u[crossing]]) / (along[v[crossing]] - along[u[crossing]])
            points.append(vertices[u[crossing]] + share[:, None] * (vertices[v[crossing]] - vertices[u[crossing]]))
        points = np.concatenate(points)
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        centres.append(centre)
        radii.append(np.linalg.norm(points - centre, axis=1).max() + 1e-9)
    return np.array(centres), np.array(radii)


@dataclass(frozen=True, eq=False)
class CollisionPairs:
    """The checked pairs of one pair policy.

    Attributes:
        policy: one of :data:`PAIR_POLICIES`.
        link_pairs: ``(L, 2)`` body indices, parent side first.
        link_pair_names: ``"link_a|link_b"`` per link pair.
        excluded_link_pairs: names of the pairs left out because their hulls touch in the standing pose.
        mesh_pairs: ``(M, 2)`` indices into :func:`link_meshes` of every mesh pair of the link pairs.
        mesh_pair_link: ``(M,)`` the link pair of each mesh pair.
    """

    policy: str
    link_pairs: np.ndarray
    link_pair_names: tuple[str, ...]
    excluded_link_pairs: tuple[str, ...]
    mesh_pairs: np.ndarray
    mesh_pair_link: np.ndarray


def _expand(links: list[tuple[int, int]], mesh_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    meshes_of = {b: np.flatnonzero(mesh_body == b) for b in np.unique(mesh_body)}
    pairs, owner = [], []
    for k, (a, b) in enumerate(links):
        for i, j in itertools.product(meshes_of.get(a, ()), meshes_of.get(b, ())):
            pairs.append((i, j))
            owner.append(k)
    return np.array(pairs, dtype=np.int64).reshape(-1, 2), np.array(owner, dtype=np.int64)


def collision_pairs(robot: G1, policy: str = PAIR_POLICIES[0],
                    touching: Callable[[BodyPoses, np.ndarray], np.ndarray] | None = None) -> CollisionPairs:
    """The link and mesh pairs checked under ``policy`` (module docstring).

    Standing contacts are the link pairs with some mesh pair touching in :attr:`G1.standing_qpos`:
    ``touching(poses, mesh_pairs) -> (M,) bool`` (default: hull distance <= 0; the self-collision filter's
    triangle-mesh mode passes its own mesh test).
    """
    if policy not in PAIR_POLICIES:
        raise ConfigurationError(f"pairs: expected one of {', '.join(PAIR_POLICIES)}, got {policy!r}")
    if touching is None:
        return _hull_pairs(robot, policy)
    return _pairs(robot, policy, touching)


@functools.lru_cache(maxsize=8)
def _hull_pairs(robot: G1, policy: str) -> CollisionPairs:
    distances = HullDistances(robot)

    def hulls_touch(poses: BodyPoses, mesh_pairs: np.ndarray) -> np.ndarray:
        rows = np.zeros(len(mesh_pairs), dtype=int)
        return distances.signed(poses.positions[rows], poses.rotations[rows], mesh_pairs)[0] <= 0.0

    return _pairs(robot, policy, hulls_touch)


def _pairs(robot: G1, policy: str, touching: Callable[[BodyPoses, np.ndarray], np.ndarray]) -> CollisionPairs:
    parents = robot.body_parents
    links = [(a, b) for a, b in itertools.combinations(range(robot.num_bodies), 2)
             if parents[a] != b and parents[b] != a]
    mesh_body = np.array([mesh.body for mesh in link_meshes(robot)])
    excluded: list[tuple[int, int]] = []
    if policy == PAIR_POLICIES[0]:
        mesh_pairs, owner = _expand(links, mesh_body)
        standing = robot.standing_qpos[None]
        poses = fk(standing[:, :3], standing[:, 3:7], standing[:, 7:], robot, sole_points=False)
        touches = np.zeros(len(links), dtype=bool)
        np.logical_or.at(touches, owner, touching(poses, mesh_pairs))
        excluded = [pair for pair, hit in zip(links, touches, strict=True) if hit]
        links = [pair for pair, hit in zip(links, touches, strict=True) if not hit]
    mesh_pairs, owner = _expand(links, mesh_body)
    names = robot.body_names
    result = CollisionPairs(
        policy=policy, link_pairs=np.array(links, dtype=np.int64).reshape(-1, 2),
        link_pair_names=tuple(f"{names[a]}|{names[b]}" for a, b in links),
        excluded_link_pairs=tuple(f"{names[a]}|{names[b]}" for a, b in excluded),
        mesh_pairs=mesh_pairs, mesh_pair_link=owner)
    for array in (result.link_pairs, result.mesh_pairs, result.mesh_pair_link):
        array.setflags(write=False)
    return result
