"""Support polygon of the feet in contact and the signed margin of a ground point to it.

The support polygon at frame ``t`` is the convex hull of the ground projections (x, y) of the sole
points of the feet in contact.  The signed margin of a point ``x`` (m, positive inside) is

    m(x) = min_{|u| = 1} ( h(u) - u . x ),    h(u) = max_k u . s_k    (support function of the hull)

which is the depth of ``x`` inside the hull, or minus its distance to the hull outside.  The minimum
over all unit directions is attained at a direction normal to a line through two sole points (a hull
edge: inside, or outside nearest to an edge) or at the direction from a sole point to ``x`` (outside,
nearest to a vertex); every other direction gives a larger value.  So the minimum over those candidate
directions is exact and vectorises over frames.  Each foot's sole points are first reduced to the
vertices of their own hull (they are coplanar in the foot frame, so the projection of the hull is the
hull of the projections).  No foot in contact: margin ``-inf``.
"""

from __future__ import annotations

import numpy as np


def hull_vertices(points_xy: np.ndarray) -> np.ndarray:
    """Indices of the convex-hull vertices of 2-D points (monotone chain), counter-clockwise."""
    pts = np.asarray(points_xy, dtype=np.float64)
    order = np.lexsort((pts[:, 1], pts[:, 0]))

    def chain(indices: np.ndarray) -> list[int]:
        out: list[int] = []
        for i in indices:
            while len(out) >= 2:
                a, b = pts[out[-2]], pts[out[-1]]
                if (b[0] - a[0]) * (pts[i][1] - a[1]) - (b[1] - a[1]) * (pts[i][0] - a[0]) > 1e-12:
                    break
                out.pop()
            out.append(int(i))
        return out

    lower, upper = chain(order), chain(order[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=int)


def support_margins(points_xy: np.ndarray, active: np.ndarray, queries: np.ndarray,
                    pairs: np.ndarray | None = None) -> np.ndarray:
    """``(T, Q)`` signed margins (m) of ``Q`` ground points per frame ``queries`` ``(T, Q, 2)`` to the hull of
    the active points ``(T, N, 2)`` (module docstring).

    ``active`` ``(T, N)`` marks the points of the feet in contact; a frame without any gives ``-inf``
    (and a NaN query gives NaN).  The candidate directions are left unnormalised: for ``d`` along a
    unit ``u``, ``h(u) - u . x = max_k d . (s_k - x) / |d|``.  A line through two points gives both of
    its normals ``±n``, whose support values are the masked maximum and minimum of ``n . s_k``, so the
    point-independent part is computed once for all queries.  Maxima run over the leading (point)
    axis: elementwise over whole ``(T, ...)`` arrays.

    ``pairs`` ``(P, 2)``: the point pairs whose lines are candidate edges (default: all
    ``N (N - 1) / 2``).  Fewer are exact as long as every possible hull edge is parallel to one of them
    (e.g. for parallelograms: two adjacent sides of each, and every pair across two of them).
    """
    pts = np.moveaxis(np.asarray(points_xy, dtype=np.float64), 1, 0)    # (N, T, 2)
    x = np.asarray(queries, dtype=np.float64)                           # (T, Q, 2)
    i, j = np.triu_indices(pts.shape[0], k=1) if pairs is None else np.asarray(pairs).T
    px, py = pts[..., 0], pts[..., 1]                                   # (N, T)
    nx, ny = py[j] - py[i], px[i] - px[j]                               # (P, T): edge normals (unnormalised)
    penalty = np.where(np.asarray(active).T, 0.0, np.inf)               # (N, T)
    dots = nx[None] * px[:, None] + ny[None] * py[:, None]              # (N, P, T)
    high = (dots - penalty[:, None]).max(axis=0)                        # (P, T): |n| h(n)
    low = (dots + penalty[:, None]).min(axis=0)                         # (P, T): -|n| h(-n)
    length = np.sqrt(nx * nx + ny * ny)
    valid = length > 1e-12                                              # coincident points give no direction
    inverse = np.where(valid, 1.0 / np.where(valid, length, 1.0), 0.0)
    xx, xy = x[..., 0].T, x[..., 1].T                                   # (Q, T)
    along = nx[:, None] * xx[None] + ny[:, None] * xy[None]             # (P, Q, T): n . x
    edge = np.minimum(high[:, None] - along, along - low[:, None]) * inverse[:, None]
    edges = np.where(valid[:, None], edge, np.inf).min(axis=0)          # (Q, T)
    # Directions from each point s_k toward x: d_k = x - s_k, value max_m d_k . (s_m - x) / |d_k|.
    rx, ry = px[:, None] - xx[None], py[:, None] - xy[None]             # (N, Q, T): s - x
    support = (-(rx[:, None] * rx[None] + ry[:, None] * ry[None]) - penalty[:, None, None]).max(axis=0)  # (N, Q, T)
    distance = np.sqrt(rx * rx + ry * ry)
    near = distance > 1e-12
    toward = np.where(near, support / np.where(near, distance, 1.0), np.inf).min(axis=0)      # (Q, T)
    margin = np.minimum(edges, toward)
    margin = np.where(np.asarray(active).any(axis=1)[None], margin, -np.inf)
    return np.where(np.isnan(x).any(axis=2), np.nan, margin.T)

def support_margin(points_xy: np.ndarray, active: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(T,)`` signed margin (m) of ``x`` ``(T, 2)`` to the hull of the active points ``(T, N, 2)``
    (:func:`support_margins` with one query per frame)."""
    return support_margins(points_xy, active, np.asarray(x, dtype=np.float64)[:, None, :])[:, 0]


def support_halfplanes(points_xy: np.ndarray, active: np.ndarray, pairs: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``(normals (T, 2P, 2), offsets (T, 2P))``: half-planes ``n . x <= h`` (unit ``n``, m) whose intersection is
    the hull of the active points ``(T, N, 2)`` (``active (T, N)``), one per side of the line through each point
    pair of ``pairs (P, 2)`` (default all; exact under the condition of :func:`support_margins`), with ``h`` the
    hull's support value ``max_k n . s_k``.  Lines that touch fewer than two active points (not an edge: redundant),
    degenerate pairs (coincident points) and frames without an active point give ``h = +inf`` (no constraint); the
    caller decides what an unsupported frame means."""
    pts = np.asarray(points_xy, dtype=np.float64)
    i, j = np.triu_indices(pts.shape[1], k=1) if pairs is None else np.asarray(pairs).T
    edge = pts[:, j] - pts[:, i]                                                 # (T, P, 2)
    normal = np.stack([edge[..., 1], -edge[..., 0]], axis=-1)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    valid = (length[..., 0] > 1e-12) & np.asarray(active).any(axis=1)[:, None]
    normal = normal / np.where(length > 1e-12, length, 1.0)
    normals = np.concatenate([normal, -normal], axis=1)                          # (T, 2P, 2)
    dots = np.einsum("tri,tki->trk", normals, pts)                               # (T, 2P, N)
    offsets = np.where(np.asarray(active)[:, None, :], dots, -np.inf).max(axis=2)
    # Only edges bound the hull: a supporting line through fewer than two active points is redundant.
    touching = (np.asarray(active)[:, None, :] & (dots >= offsets[..., None] - 1e-9)).sum(axis=2) >= 2
    return normals, np.where(np.concatenate([valid, valid], axis=1) & touching, offsets, np.inf)
