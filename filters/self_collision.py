"""Self-collision filter: penetration between G1 links, on the convex hulls of the link meshes.

Geometry
--------
The link meshes, their convex hulls and the checked link pairs are the robot's collision model,
:mod:`beat2g1.robot.collision` (one definition, shared with the retargeter, which keeps its arms and legs
clear of the same hulls): the 35 visual STL meshes on 30 bodies, placed with their geom poses as authored
in the MJCF (tested: the placed vertices coincide with ``model.mesh_vert`` placed by
``data.geom_xpos/geom_xmat`` to 1e-8 m).

Each link mesh is replaced by its convex hull (``geometry = "convex_hull"``, the default), because a
hull pair has a penetration depth: the length of the smallest translation that separates the two
hulls, in metres.  The triangle-mesh alternative (``geometry = "mesh"``, fcl BVH models) only says
*whether* surfaces intersect (fcl's BVH "depth" is that of one triangle pair, and a link fully inside
another is not seen); in that mode the verdict comes from the meshes and the depth of an
intersecting pair is still measured on its hulls.  Measured by ``perf/quality_filters.py`` on 9,000 frames
(20 gesture-like clips, 5 with the arms kept close to the body, 5 blending into a hand-through-torso
pose): every frame in which meshes intersect is a hull collision too (hull contains mesh, 0 mesh-only
frames); hulls flag 4 % more frames (34 of 881) where links are close but the meshes do not touch, the
hull filling the meshes' concavities (torso flanks under the arms, hip shells), with hull depths of
0.8 mm median and 12.5 mm at most on those frames.  The rule's depth threshold sits above that.

Narrow phase and depth
----------------------
python-fcl's GJK (libccd) decides whether two hulls intersect.  Its EPA penetration depth is *not*
used: measured by ``perf/quality_filters.py`` against MuJoCo's native GJK/EPA on the same hulls, fcl's EPA is
right for most pairs (median error 1 um) but over-estimates deep penetrations of these
1,000-3,000-vertex hulls by up to 55 mm (p99 19 mm over 1,476 colliding mesh pairs; ``GST_INDEP`` is
worse), and python-fcl exposes no EPA tolerance or iteration limit.  The depth of each colliding pair
is therefore computed by ``mujoco.mj_geomDistance`` on the same convex hulls (the collision model's
:class:`~beat2g1.robot.collision.HullDistances`: about 6 us per call), in the world frame.  An
independent direction search (the minimum over 20,000 directions of the hulls' overlap, pure numpy; an
upper bound of the depth) exceeds it by 0 to 0.42 mm.

Pairs
-----
The collision model's pair policies (:func:`beat2g1.robot.collision.collision_pairs`): all pairs of the 30
bodies except parent-child pairs and, by default, the 3 link pairs whose hulls touch in the standing pose
(left/right knee-ankle_roll and waist_yaw-torso): 403 link pairs, 544 mesh pairs.

Acceleration (verdicts identical to the brute-force all-pairs check)
--------------------------------------------------------------------
Per chunk of frames, vectorised over frames and mesh pairs:

1. bounding spheres of the hulls (centre = centre of the hull's bounding box in its body frame):
   a pair with ``|c_a - c_b| > r_a + r_b + margin`` cannot touch;
2. oriented bounding boxes of the hulls (principal axes of the hull vertices), in the frame of link
   ``a``: the separating-axis test on the 15 box axes; separated boxes cannot contain touching hulls;
3. only the remaining (frame, pair) candidates go to fcl, with hull ``a`` fixed at the identity and
   hull ``b`` at the relative pose ``R_a^T R_b``, ``R_a^T (p_b - p_a)`` (one transform per call);
4. colliding pairs get their depth from MuJoCo (above).

Both culls are conservative (the containers contain the hulls, and the margin of 0.1 mm exceeds
GJK's tolerance), so skipped pairs are exactly pairs fcl would call separated.  The brute-force
reference (:meth:`SelfCollisionChecker.check_brute_force`) sets every hull's world pose and calls fcl
on all 544 pairs of every frame.  On the 9,000 frames above the two agree on every frame (0 verdict
mismatches); the culls leave about 9 fcl calls per frame out of 544.

Statistics per clip: ``max_depth_m`` (deepest penetration over frames and pairs, 0 without
collision), ``collision_frames`` (frames where any pair collides, any depth), ``collision_fraction``,
``worst_pair`` (``"link_a|link_b"``, parent-side link first, ``""`` without collision),
``worst_frame`` (-1 without collision) and ``link_pairs`` (pairs checked).
"""

from __future__ import annotations

import itertools
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import fcl
import numpy as np

from beat2g1.robot import G1, BodyPoses
from beat2g1.robot.collision import PAIR_POLICIES, HullDistances, LinkMesh, collision_pairs, link_meshes
from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter, Parameter
from filters.rules import Rule

GEOMETRIES = ("convex_hull", "mesh")
#: Culling margin (m): far larger than GJK's tolerance, far smaller than any geometry.
CULL_MARGIN_M = 1e-4
#: Frames per vectorised culling chunk (bounded memory: ~200 kB per frame of temporaries).
CHUNK_FRAMES = 512
#: Checkers kept per thread by :meth:`SelfCollisionChecker.for_robot` (robot x geometry x pair policy).
CHECKERS_PER_THREAD = 4


@dataclass(frozen=True)
class CollisionFrames:
    """Self-collision of every frame of a clip.

    Attributes:
        colliding: ``(T,)`` some link pair touches or penetrates.
        depth_m: ``(T,)`` deepest penetration of the frame in metres (0 where none).
        worst_pair: ``(T,)`` index into :attr:`SelfCollisionChecker.link_pair_names` of the deepest
            pair of the frame, -1 where none.
        pair_depth_m: ``(L,)`` deepest penetration of each link pair over the clip, -1 if it never touches.
        counts: (frame, mesh pair) tests done at each stage: ``"pairs"`` (all), ``"sphere"``
            (passed the sphere cull), ``"box"`` (passed the box cull), ``"narrow"`` (fcl calls).
        hit_frames, hit_mesh_pairs, hit_depth_m: ``(n,)`` every colliding (frame, mesh pair): the
            frame, the row of :attr:`SelfCollisionChecker.mesh_pairs`, and the depth.
    """

    colliding: np.ndarray
    depth_m: np.ndarray
    worst_pair: np.ndarray
    pair_depth_m: np.ndarray
    counts: dict[str, int]
    hit_frames: np.ndarray
    hit_mesh_pairs: np.ndarray
    hit_depth_m: np.ndarray


class SelfCollisionChecker:
    """Collision model of one robot: link meshes, checked pairs, culling volumes, fcl and MuJoCo objects.

    Args:
        robot: the embodiment.
        geometry: ``"convex_hull"`` or ``"mesh"`` (verdicts from BVH triangle meshes; see the module
            docstring).
        pairs: one of :data:`PAIR_POLICIES`.

    A checker holds mutable fcl objects and a MuJoCo ``MjData``: it must not be used by two threads at
    once.  :meth:`for_robot` gives each thread its own (see there); the immutable parts (link meshes,
    the collidable MuJoCo model) are shared.
    """

    def __init__(self, robot: G1, geometry: str = "convex_hull", pairs: str = PAIR_POLICIES[0]):
        if geometry not in GEOMETRIES:
            raise ValueError(f"geometry: expected one of {', '.join(GEOMETRIES)}, got {geometry!r}")
        self.robot, self.geometry, self.pairs = robot, geometry, pairs
        self.meshes = link_meshes(robot)
        self._mesh_body = np.array([mesh.body for mesh in self.meshes])
        # Identity-posed copy ("anchor") and freely posed copy ("moving") of every mesh: a geometry
        # must not be shared between two fcl objects (each takes ownership of its pointer).
        self._anchor = [fcl.CollisionObject(self._shape(mesh)) for mesh in self.meshes]
        self._moving = [fcl.CollisionObject(self._shape(mesh)) for mesh in self.meshes]
        self._request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        self._distances = HullDistances(robot)
        self._culling_volumes()
        # Standing contacts under this checker's own geometry (the meshes do not touch where their hulls do).
        chosen = collision_pairs(robot, pairs, None if geometry == "convex_hull" else self._touching)
        self.link_pairs, self.link_pair_names = chosen.link_pairs, chosen.link_pair_names
        self.excluded_link_pairs = chosen.excluded_link_pairs
        self.mesh_pairs, self.mesh_pair_link = chosen.mesh_pairs, chosen.mesh_pair_link

    @staticmethod
    def for_robot(robot: G1, geometry: str = "convex_hull", pairs: str = PAIR_POLICIES[0]) -> SelfCollisionChecker:
        """This thread's cached checker for ``robot``; building one takes about 1 s (the meshes are loaded
        once per process).

        The cache is per thread and holds at most :data:`CHECKERS_PER_THREAD` checkers (least recently
        used dropped first), so every executor that exists is safe: the local process pool and Ray run
        each task in a worker process (one cache per process, one task at a time), and plain threads
        (a thread pool, a threaded Ray actor) each get their own checker instead of sharing mutable
        fcl objects and ``MjData``.
        """
        return _cached_checker(robot, geometry, pairs)

    def _shape(self, mesh: LinkMesh):
        if self.geometry == "convex_hull":
            faces = np.column_stack([np.full(len(mesh.hull_faces), 3), mesh.hull_faces]).ravel()
            return fcl.Convex(mesh.hull_vertices, len(mesh.hull_faces), faces)
        model = fcl.BVHModel()
        model.beginModel(len(mesh.vertices), len(mesh.faces))
        model.addSubModel(mesh.vertices, mesh.faces)
        model.endModel()
        return model

    def _culling_volumes(self) -> None:
        centres, radii, box_rotation, box_centre, box_half = [], [], [], [], []
        for mesh in self.meshes:
            points = mesh.hull_vertices
            centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
            centres.append(centre)
            radii.append(np.linalg.norm(points - centre, axis=1).max())
            # Box axes: principal axes of the hull's vertices (a min-volume OBB costs ~0.1 s per mesh).
            middle = points.mean(axis=0)
            rotation = np.linalg.eigh(np.cov((points - middle).T))[1]
            local = (points - middle) @ rotation
            middle = middle + rotation @ (0.5 * (local.min(axis=0) + local.max(axis=0)))
            half = np.abs((points - middle) @ rotation).max(axis=0)  # contains every hull vertex
            box_rotation.append(rotation)
            box_centre.append(middle)
            box_half.append(half)
        self._sphere_centre, self._sphere_radius = np.array(centres), np.array(radii)
        self._box_rotation, self._box_centre = np.array(box_rotation), np.array(box_centre)
        self._box_half = np.array(box_half) + 0.5 * CULL_MARGIN_M

    def _touching(self, poses: BodyPoses, mesh_pairs: np.ndarray) -> np.ndarray:
        """``(M,)`` fcl's verdict on ``mesh_pairs`` in the first frame of ``poses`` (this checker's geometry)."""
        for obj, body in zip(self._moving, self._mesh_body, strict=True):
            obj.setRotation(poses.rotations[0, body])
            obj.setTranslation(poses.positions[0, body])
        return np.array([fcl.collide(self._moving[a], self._moving[b], self._request, fcl.CollisionResult()) > 0
                         for a, b in mesh_pairs.tolist()], dtype=bool)

    @property
    def num_link_pairs(self) -> int:
        return len(self.link_pair_names)

    # ----------------------------------------------------------------------------------------------
    def check(self, poses: BodyPoses) -> CollisionFrames:
        """Self-collision of every frame: the two culls of the module docstring, fcl, MuJoCo depths."""
        self._check_poses(poses)
        frames = poses.positions.shape[0]
        # Frame-last storage behind the BodyPoses views: (B, 3, T) and (B, 3, 3, T).
        position = poses.positions.transpose(1, 2, 0)
        rotation = poses.rotations.transpose(1, 2, 3, 0)
        hits_t, hits_pair = [], []
        counts = {"pairs": frames * len(self.mesh_pairs), "sphere": 0, "box": 0, "narrow": 0}
        for start in range(0, frames, CHUNK_FRAMES):
            stop = min(start + CHUNK_FRAMES, frames)
            t, pair, rel_rotation, rel_translation = self._candidates(
                position[..., start:stop], rotation[..., start:stop], counts)
            hit = self._narrow_phase(pair, rel_rotation, rel_translation)
            hits_t.append(t[hit] + start)
            hits_pair.append(pair[hit])
        counts["narrow"] = counts["box"]
        t, pair = np.concatenate(hits_t), np.concatenate(hits_pair)
        return self._summarise(frames, t, pair, self.depths(poses, t, self.mesh_pairs[pair]), counts)

    def check_brute_force(self, poses: BodyPoses) -> CollisionFrames:
        """Reference check: every hull placed in the world frame, fcl on every mesh pair of every frame."""
        self._check_poses(poses)
        return self._brute_force(poses, self.mesh_pairs, self.mesh_pair_link, self.num_link_pairs)

    def depths(self, poses: BodyPoses, frames: np.ndarray, mesh_pairs: np.ndarray) -> np.ndarray:
        """Penetration depth (m, >= 0) of mesh pairs ``(n, 2)`` at ``frames`` ``(n,)``, by MuJoCo on the hulls
        (:meth:`beat2g1.robot.collision.HullDistances.depths`); a pair that only touches has depth 0."""
        return self._distances.depths(poses, frames, mesh_pairs)

    def fcl_epa_depths(self, poses: BodyPoses, frames: np.ndarray, mesh_pairs: np.ndarray) -> np.ndarray:
        """python-fcl's own EPA depth (m; -1 where fcl finds no collision): for comparison only (docstring)."""
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
        out = np.full(len(frames), -1.0)
        for k, (t, (a, b)) in enumerate(zip(frames.tolist(), mesh_pairs.tolist(), strict=True)):
            for obj, mesh in ((self._moving[a], a), (self._moving[b], b)):
                obj.setRotation(poses.rotations[t, self._mesh_body[mesh]])
                obj.setTranslation(poses.positions[t, self._mesh_body[mesh]])
            result = fcl.CollisionResult()
            if fcl.collide(self._moving[a], self._moving[b], request, result):
                out[k] = result.contacts[0].penetration_depth
        return out

    def _check_poses(self, poses: BodyPoses) -> None:
        if poses.asset_sha256 != self.robot.asset.sha256 or poses.positions.shape[1] != self.robot.num_bodies:
            raise ValueError(
                f"poses: computed for robot asset {poses.asset_sha256[:12]} with {poses.positions.shape[1]} "
                f"bodies; this checker's robot is {self.robot.asset.sha256[:12]} with {self.robot.num_bodies}"
            )

    def _brute_force(self, poses: BodyPoses, mesh_pairs, pair_link, num_links) -> CollisionFrames:
        frames = poses.positions.shape[0]
        world = self._moving
        hits_t, hits_pair = [], []
        for t in range(frames):
            for obj, body in zip(world, self._mesh_body, strict=True):
                obj.setRotation(poses.rotations[t, body])
                obj.setTranslation(poses.positions[t, body])
            for k, (a, b) in enumerate(mesh_pairs.tolist()):
                if fcl.collide(world[a], world[b], self._request, fcl.CollisionResult()):
                    hits_t.append(t)
                    hits_pair.append(k)
        total = frames * len(mesh_pairs)
        counts = {"pairs": total, "sphere": total, "box": total, "narrow": total}
        t, pair = np.array(hits_t, dtype=np.int64), np.array(hits_pair, dtype=np.int64)
        depth = self.depths(poses, t, mesh_pairs[pair])
        return self._summarise(frames, t, pair, depth, counts, pair_link, num_links)

    def _candidates(self, position, rotation, counts):
        """(frame, mesh pair) candidates surviving both culls, with ``b``'s pose in ``a``'s frame."""
        a, b = self.mesh_pairs[:, 0], self.mesh_pairs[:, 1]
        body = self._mesh_body
        # 1. Bounding spheres: world centres (G, 3, n) = p_body + R_body c.
        centre = position[body] + np.einsum("gijt,gj->git", rotation[body], self._sphere_centre)
        gap = centre[a] - centre[b]
        distance2 = np.einsum("pit,pit->pt", gap, gap)
        reach = self._sphere_radius[a] + self._sphere_radius[b] + CULL_MARGIN_M
        pair, t = np.nonzero(distance2 <= (reach * reach)[:, None])
        counts["sphere"] += pair.size
        # Relative pose of b in a's body frame: R = R_a^T R_b, p = R_a^T (p_b - p_a).
        ba, bb = body[a[pair]], body[b[pair]]
        rot_a = rotation[ba, :, :, t]                                       # (n, 3, 3)
        rel_rotation = np.matmul(rot_a.transpose(0, 2, 1), rotation[bb, :, :, t])
        rel_translation = np.einsum("nji,nj->ni", rot_a, position[bb, :, t] - position[ba, :, t])
        # 2. Oriented boxes, separating-axis test in a's frame (15 axes).
        ga, gb = a[pair], b[pair]
        box_a = self._box_rotation[ga]
        axes_b = np.matmul(rel_rotation, self._box_rotation[gb])            # b's box axes in a's frame
        centre_b = np.einsum("nij,nj->ni", rel_rotation, self._box_centre[gb]) + rel_translation
        c = np.matmul(box_a.transpose(0, 2, 1), axes_b)                     # C_ij = A_i . B_j
        abs_c = np.abs(c) + 1e-12
        d = np.einsum("nji,nj->ni", box_a, centre_b - self._box_centre[ga])  # centre offset on A's axes
        ea, eb = self._box_half[ga], self._box_half[gb]
        separated = (np.abs(d) > ea + np.einsum("nij,nj->ni", abs_c, eb)).any(axis=1)
        d_b = np.einsum("nij,ni->nj", c, d)
        separated |= (np.abs(d_b) > eb + np.einsum("nij,ni->nj", abs_c, ea)).any(axis=1)
        for i, j in itertools.product(range(3), range(3)):
            i1, i2, j1, j2 = (i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3
            radius = (ea[:, i1] * abs_c[:, i2, j] + ea[:, i2] * abs_c[:, i1, j]
                      + eb[:, j1] * abs_c[:, i, j2] + eb[:, j2] * abs_c[:, i, j1])
            separated |= np.abs(d[:, i2] * c[:, i1, j] - d[:, i1] * c[:, i2, j]) > radius
        keep = ~separated
        counts["box"] += int(keep.sum())
        return t[keep], pair[keep], rel_rotation[keep], rel_translation[keep]

    def _narrow_phase(self, pair: np.ndarray, rel_rotation: np.ndarray, rel_translation: np.ndarray) -> np.ndarray:
        """fcl GJK on each candidate (hull ``a`` at the identity): True where the hulls intersect."""
        hit = np.zeros(pair.size, dtype=bool)
        anchor, moving, request = self._anchor, self._moving, self._request
        a_list = self.mesh_pairs[pair, 0].tolist()
        b_list = self.mesh_pairs[pair, 1].tolist()
        for k, (a, b) in enumerate(zip(a_list, b_list, strict=True)):
            obj = moving[b]
            obj.setRotation(rel_rotation[k])
            obj.setTranslation(rel_translation[k])
            if fcl.collide(anchor[a], obj, request, fcl.CollisionResult()):
                hit[k] = True
        return hit

    def _summarise(self, frames, t, pair, depth, counts, pair_link=None, num_links=None) -> CollisionFrames:
        pair_link = self.mesh_pair_link if pair_link is None else pair_link
        num_links = self.num_link_pairs if num_links is None else num_links
        link = pair_link[pair]
        colliding = np.zeros(frames, dtype=bool)
        colliding[t] = True
        frame_depth = np.zeros(frames)
        worst = np.full(frames, -1, dtype=np.int64)
        if t.size:
            order = np.lexsort((depth, t))           # by frame, then depth: last of each frame is deepest
            last = np.r_[t[order][1:] != t[order][:-1], True]
            chosen = order[last]
            frame_depth[t[chosen]] = depth[chosen]
            worst[t[chosen]] = link[chosen]
        pair_depth = np.full(num_links, -1.0)
        np.maximum.at(pair_depth, link, depth)
        return CollisionFrames(colliding=colliding, depth_m=frame_depth, worst_pair=worst,
                               pair_depth_m=pair_depth, counts=counts, hit_frames=t, hit_mesh_pairs=pair,
                               hit_depth_m=depth)


_THREAD = threading.local()


def _cached_checker(robot: G1, geometry: str, pairs: str) -> SelfCollisionChecker:
    """The calling thread's checker: an LRU of :data:`CHECKERS_PER_THREAD` (see ``for_robot``)."""
    cache: OrderedDict = _THREAD.__dict__.setdefault("checkers", OrderedDict())
    key = (robot, geometry, pairs)
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    checker = cache[key] = SelfCollisionChecker(robot, geometry, pairs)
    while len(cache) > CHECKERS_PER_THREAD:
        cache.popitem(last=False)
    return checker


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip self-collision statistics (module docstring) under the ``[self_collision]`` parameters."""
    checker = SelfCollisionChecker.for_robot(clip.robot, section.geometry, section.pairs)
    return summary(checker.check(clip.poses), checker)


def summary(frames: CollisionFrames, checker: SelfCollisionChecker) -> dict[str, float | int | str]:
    """The statistics of a :class:`CollisionFrames` (also used for the brute-force reference)."""
    worst_frame = int(np.argmax(frames.depth_m)) if frames.colliding.any() else -1
    if worst_frame >= 0 and not frames.colliding[worst_frame]:
        worst_frame = int(np.flatnonzero(frames.colliding)[0])
    collisions = int(frames.colliding.sum())
    worst_pair = checker.link_pair_names[frames.worst_pair[worst_frame]] if worst_frame >= 0 else ""
    return {
        "self_collision.link_pairs": checker.num_link_pairs,
        "self_collision.max_depth_m": float(frames.depth_m.max(initial=0.0)),
        "self_collision.collision_frames": collisions,
        "self_collision.collision_fraction": collisions / frames.colliding.size,
        "self_collision.worst_pair": worst_pair,
        "self_collision.worst_frame": worst_frame,
    }


FILTER = Filter(
    name="self_collision",
    statistics=statistics,
    parameters=(
        Parameter(key="geometry", default="convex_hull", unit="", choices=GEOMETRIES,
                  why="link geometry; convex hulls give a GJK/EPA penetration depth (module docstring: measured "
                      "choice)"),
        Parameter(key="pairs", default=PAIR_POLICIES[0], unit="", choices=PAIR_POLICIES,
                  why="link pairs checked; parent-child pairs overlap at the joint, and pairs whose hulls touch in "
                      "the standing pose (knee/ankle_roll, waist_yaw/torso) are structural, not defects"),
    ),
    rules=(
        Rule(key="max_depth_m", default=0.02, unit="m", meaning="links penetrate deeper than the allowed depth",
             why="deeper than the hulls' over-approximation where the meshes do not touch (measured <= 12.5 mm, "
                 "p99 10.8 mm, perf/quality_filters.py), well below a hand or forearm through the body (4-10 cm)"),
        Rule(key="collision_fraction", default=math.inf, unit="1",
             meaning="links touch in too large a share of the frames",
             why="a share of frames; off: touching hulls without depth are not a defect by themselves"),
    ),
)
