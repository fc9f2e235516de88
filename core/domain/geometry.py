"""Plane geometry for sketches and terrain: convex hulls, hull reduction, polygon checks, containment.

Polygons are (n, 2) float64 arrays of vertices in order, counter-clockwise, never repeating
the first vertex at the end: a repeated closing vertex would give the softmax model a
degenerate zero-length edge.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import ConvexHull, QhullError

from harps.core.errors import GeometryError
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


def distinct_points(points: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """The rows of ``points`` with exact or near duplicates (within ``tolerance``) removed, in order."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return pts
    keys = np.round(pts / max(tolerance, 1e-12)).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return pts[np.sort(first)]


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area: positive for counter-clockwise vertex order."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def centroid(polygon: np.ndarray) -> np.ndarray:
    """Area centroid of a simple polygon."""
    x, y = polygon[:, 0], polygon[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    if abs(area) < 1e-12:
        mean: np.ndarray = polygon.mean(axis=0)
        return mean
    weighted: np.ndarray = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)
    return weighted


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of ``points`` (Qhull), counter-clockwise.

    Raises :class:`GeometryError` for fewer than three distinct points or points on one line.
    """
    pts = distinct_points(points)
    if len(pts) < 3:
        raise GeometryError(
            f"a sketch needs at least 3 distinct points, got {len(pts)}: add points around the landmark"
        )
    try:
        hull = ConvexHull(pts)
    except QhullError as exc:
        raise GeometryError(
            "the points lie on one line, so they enclose no area: sketch around the landmark, not along it"
        ) from exc
    vertices = pts[hull.vertices]  # Qhull gives 2-D hull vertices counter-clockwise
    if signed_area(vertices) < 0:
        vertices = vertices[::-1]
    return np.ascontiguousarray(vertices)


def deflection_angles(polygon: np.ndarray) -> np.ndarray:
    """Turning angle at each vertex between edges v[i-1]->v[i] and v[i]->v[i+1] (paper, Algorithm 1)."""
    incoming = polygon - np.roll(polygon, 1, axis=0)
    outgoing = np.roll(polygon, -1, axis=0) - polygon
    norms = np.linalg.norm(incoming, axis=1) * np.linalg.norm(outgoing, axis=1)
    cosine = np.einsum("ij,ij->i", incoming, outgoing) / np.where(norms > 0, norms, 1.0)
    angles: np.ndarray = np.arccos(np.clip(cosine, -1.0, 1.0))
    return angles


def reduce_hull(hull: np.ndarray, target: int) -> np.ndarray:
    """Sequential convex hull reduction (paper, Algorithm 1): drop the least deflected vertex until ``target`` remain.

    A hull with ``target`` vertices or fewer is returned unchanged. Removing vertices of a
    convex polygon keeps it convex; ties go to the lowest index, so the result is deterministic.
    """
    if target < 3:
        raise ValueError(f"a polygon keeps at least 3 vertices, asked for {target}")
    poly = np.asarray(hull, dtype=np.float64)
    while len(poly) > target:
        poly = np.delete(poly, int(np.argmin(deflection_angles(poly))), axis=0)
    return np.ascontiguousarray(poly)


def is_convex(polygon: np.ndarray, tolerance: float = 1e-9) -> bool:
    """True when every turn of the counter-clockwise ``polygon`` is a left turn (or straight)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    c = np.roll(polygon, -2, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - b[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - b[:, 0])
    return bool(np.all(cross >= -tolerance))


def inflate_convex(polygon: np.ndarray, margin: float) -> np.ndarray:
    """The convex polygon with every edge moved outward by ``margin`` (mitred corners, same vertex count)."""
    n = len(polygon)
    edges = np.roll(polygon, -1, axis=0) - polygon
    lengths = np.linalg.norm(edges, axis=1)
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / lengths[:, None]  # outward for CCW
    offsets = np.einsum("ij,ij->i", normals, polygon) + margin
    out = np.empty_like(polygon)
    for i in range(n):
        j = (i - 1) % n  # vertex i joins edge j (incoming) and edge i (outgoing)
        a = np.array([normals[j], normals[i]])
        out[i] = np.linalg.solve(a, np.array([offsets[j], offsets[i]]))
    return out


def minimum_width(polygon: np.ndarray) -> float:
    """The convex polygon's smallest extent across: the least, over its edges, of the farthest
    vertex's distance from the edge's line (a convex polygon's narrowest direction is an edge's normal)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    depth = np.einsum("ij,ij->i", normals, polygon)[:, None] - normals @ polygon.T
    return float(np.min(np.max(depth, axis=1)))


def bearing_deg(dx: float, dy: float) -> float:
    """Compass bearing of a direction in degrees: 0 north, 90 east (x east, y north)."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


@njit(cache=CACHE_KERNELS, nogil=True)
def point_in_polygon(x: float, y: float, vertices: np.ndarray, n: int) -> bool:
    """Even-odd ray casting for the first ``n`` rows of ``vertices``; works for non-convex polygons."""
    inside = False
    j = n - 1
    for i in range(n):
        xi = vertices[i, 0]
        yi = vertices[i, 1]
        xj = vertices[j, 0]
        yj = vertices[j, 1]
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


def distance_to_polygon(x: float, y: float, polygon: np.ndarray) -> float:
    """Distance from (x, y) to the polygon's area: 0 inside, else to the nearest edge."""
    return float(distances_to_polygon(np.array([[x, y]], dtype=np.float64), polygon)[0])


def distances_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance from every row of ``points`` (``(N, 2)``) to the polygon's area: 0 inside, else to
    the nearest edge."""
    out = np.empty(len(points))
    _distances_to_polygon(
        np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(polygon, dtype=np.float64), out
    )
    return out


_TINY = float(np.finfo(np.float64).tiny)
"""A floor for an edge's squared length: a repeated vertex's zero-length edge gives t = 0 (its vertex)."""


@njit(cache=CACHE_KERNELS, nogil=True)
def _distances_to_polygon(points: np.ndarray, vertices: np.ndarray, out: np.ndarray) -> None:
    n = vertices.shape[0]
    for k in range(points.shape[0]):
        x = points[k, 0]
        y = points[k, 1]
        if point_in_polygon(x, y, vertices, n):
            out[k] = 0.0
            continue
        best = np.inf
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            ex = vertices[j, 0] - vertices[i, 0]
            ey = vertices[j, 1] - vertices[i, 1]
            px = x - vertices[i, 0]
            py = y - vertices[i, 1]
            t = min(max((px * ex + py * ey) / max(ex * ex + ey * ey, _TINY), 0.0), 1.0)
            best = min(best, math.hypot(px - t * ex, py - t * ey))
        out[k] = best


@njit(cache=CACHE_KERNELS, nogil=True)
def points_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Containment of every row of ``points`` in one polygon."""
    out = np.empty(points.shape[0], dtype=np.bool_)
    n = vertices.shape[0]
    for k in range(points.shape[0]):
        out[k] = point_in_polygon(points[k, 0], points[k, 1], vertices, n)
    return out
