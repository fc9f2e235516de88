"""Softmax likelihood models synthesised from a convex polygon, and the relations they answer.

Construction (Sweet & Ahmed 2016): for a convex polygon with M edges, class 0 (interior) has
zero weights and class i+1 has weights ``k * n_i`` and bias ``-k * d_i``, where ``n_i`` is
edge i's outward unit normal and ``n_i . x = d_i`` its line. Class i+1 beats the interior
exactly outside edge i, and two exterior classes split at the vertex they share, so the M+1
classes tile the plane along the polygon.

The model lives in coordinates centred on the polygon's centroid and scaled by its frame
scale: the square root of its area, or its width across where that is smaller. The steepness
``k`` is per frame unit, so the same shape gives the same probabilities wherever it is drawn and
however large (in map coordinates, large or far-away sketches would get sharper or flatter
models), and a thin sketch's edges are as sharp across it as a square's: with the square root
of the area alone, a river 24 m wide and 700 m long had P(Inside) = 0.6 on its centreline.

Relations: Inside is the interior class and Near the interior class of a second model on the
polygon inflated by a margin proportional to its size (the square root of its area). The
compass relations are the exterior mass times a four-class compass softmax over the direction
from the polygon's nearest point: ``p(East | x) = (1 - p(Inside | x)) * p_compass(East | d(x))``
where ``d(x)`` is the unit vector from the nearest boundary point to x (outside), or the
outward normal of the nearest edge (inside). "East of the river" then means east of the river
where it is nearest, as a person means it: a bearing from the centroid called a point 130 m
east of a long north-south river "north" (p(East) = 0.001) when it lay level with the
river's northern half. The paper labels whole exterior classes with a direction instead
(Monte Carlo auto-labelling); a class then answers for every point it wins, so a hexagon's
east edge class gave p(East) = 0.75 well east of it and a diamond's classes 0.5 in every
direction. The product keeps the M+1 class geometry, and the direction is scale free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from harps.core.domain.geometry import centroid, inflate_convex, is_convex, minimum_width, signed_area
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

RELATIONS: tuple[str, ...] = ("inside", "near", "north", "south", "east", "west")
"""Spatial relations, index = relation id. Compass relations are ids 2..5."""
INSIDE, NEAR, NORTH, SOUTH, EAST, WEST = range(6)
FIRST_COMPASS = NORTH


@dataclass(frozen=True)
class SoftmaxModel:
    """A softmax classifier over the plane in a sketch's own frame: ``p(c | x)`` for classes c."""

    centre: np.ndarray
    """Origin of the model's frame (map metres): the polygon's centroid."""
    scale: float
    """Metres per unit of the frame: the square root of the polygon's area."""
    weights: np.ndarray
    """(C, 3) rows ``(w_x, w_y, b)``: class c's logit is ``w_x u + w_y v + b`` at frame point (u, v)."""

    @property
    def n_classes(self) -> int:
        """Number of classes C (interior first)."""
        return int(self.weights.shape[0])

    def probabilities(self, points: np.ndarray) -> np.ndarray:
        """``p(c | x)`` for map points, shape (n, C); each row sums to 1."""
        u = (np.asarray(points, dtype=np.float64).reshape(-1, 2) - self.centre) / self.scale
        logits = u @ self.weights[:, :2].T + self.weights[:, 2]
        logits -= logits.max(axis=1, keepdims=True)
        e = np.exp(logits)
        p: np.ndarray = e / e.sum(axis=1, keepdims=True)
        return p


def polygon_softmax(polygon: np.ndarray, steepness: float, centre: np.ndarray, scale: float) -> SoftmaxModel:
    """The M+1 class model of a convex counter-clockwise polygon in the frame (centre, scale)."""
    if signed_area(polygon) <= 0 or not is_convex(polygon):
        raise ValueError("polygon_softmax needs a convex polygon in counter-clockwise order")
    u = (polygon - centre) / scale
    edges = np.roll(u, -1, axis=0) - u
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", normals, u)
    weights = np.zeros((len(u) + 1, 3))
    weights[1:, :2] = steepness * normals
    weights[1:, 2] = -steepness * offsets
    return SoftmaxModel(centre=np.asarray(centre, dtype=np.float64), scale=float(scale), weights=weights)


COMPASS_DIRECTIONS = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])
"""Unit vectors of north, south, east and west (relation ids 2..5), x east and y north."""


def outward_directions(outline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Unit vectors (n, 2) from the convex counter-clockwise ``outline``'s nearest boundary point
    to each point outside it, and the nearest edge's outward normal for points inside or on it."""
    a = outline
    edge = np.roll(outline, -1, axis=0) - a
    length2 = np.einsum("ij,ij->i", edge, edge)
    normals = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.sqrt(length2)[:, None]
    rel = points[:, None, :] - a[None, :, :]  # (n, M, 2) from every vertex
    signed = np.einsum("nmk,mk->nm", rel, normals)  # distance outside each edge's line
    t = np.clip(np.einsum("nmk,mk->nm", rel, edge) / length2, 0.0, 1.0)
    offset = rel - t[:, :, None] * edge[None, :, :]  # from the nearest point of every edge
    nearest = np.argmin(np.einsum("nmk,nmk->nm", offset, offset), axis=1)
    rows = np.arange(len(points))
    away = offset[rows, nearest]
    out: np.ndarray = normals[np.argmax(signed, axis=1)].copy()
    outside = signed.max(axis=1) > 0.0
    out[outside] = away[outside] / np.linalg.norm(away[outside], axis=1)[:, None]
    return out


@dataclass(frozen=True)
class RelationModel:
    """The likelihood of every relation of one sketch: Inside, Near and the four compass directions."""

    classes: SoftmaxModel
    """The M+1 class model of the reduced polygon."""
    near: SoftmaxModel
    """The model of the inflated polygon, in the same frame: its interior class is Near."""
    outline: np.ndarray
    """The reduced polygon in the frame's coordinates (M, 2): compass directions start at its nearest point."""
    compass_steepness: float
    """Steepness of the compass softmax over the unit direction from the polygon."""

    def probability(self, relation: int, points: np.ndarray) -> np.ndarray:
        """``p(relation holds | x)`` at map points (n,)."""
        if relation == INSIDE:
            return self.classes.probabilities(points)[:, 0]
        if relation == NEAR:
            return self.near.probabilities(points)[:, 0]
        if FIRST_COMPASS <= relation < len(RELATIONS):
            u = (np.asarray(points, dtype=np.float64).reshape(-1, 2) - self.classes.centre) / self.classes.scale
            logits = self.compass_steepness * (outward_directions(self.outline, u) @ COMPASS_DIRECTIONS.T)
            logits -= logits.max(axis=1, keepdims=True)
            e = np.exp(logits)
            compass = e[:, relation - FIRST_COMPASS] / e.sum(axis=1)
            outside: np.ndarray = (1.0 - self.classes.probabilities(points)[:, 0]) * compass
            return outside
        raise ValueError(f"unknown relation id {relation}")


def frame_scale(polygon: np.ndarray) -> float:
    """Metres per frame unit of a convex polygon: the square root of its area, or its width across
    where that is smaller (a square's width is the root of its area; a river's is far less)."""
    return min(math.sqrt(signed_area(polygon)), minimum_width(polygon))


def relation_model(
    polygon: np.ndarray, steepness: float, near_margin: float, compass_steepness: float
) -> RelationModel:
    """Relations of a convex polygon; ``near_margin`` is the inflation as a fraction of the sketch
    size (the square root of its area, so "near" a long river reaches as far as near a town)."""
    centre = centroid(polygon)
    scale = frame_scale(polygon)
    classes = polygon_softmax(polygon, steepness, centre, scale)
    reach = near_margin * math.sqrt(signed_area(polygon))
    near = polygon_softmax(inflate_convex(polygon, reach), steepness, centre, scale)
    outline = np.ascontiguousarray((polygon - centre) / scale)
    return RelationModel(classes=classes, near=near, outline=outline, compass_steepness=float(compass_steepness))


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def class_probability(weights: np.ndarray, n_classes: int, c: int, u: float, v: float) -> float:
    """``p(c | u, v)`` for a (C, 3) weight block in frame coordinates (stable softmax)."""
    top = -np.inf
    for j in range(n_classes):
        z = weights[j, 0] * u + weights[j, 1] * v + weights[j, 2]
        if z > top:
            top = z
    total = 0.0
    mine = 0.0
    for j in range(n_classes):
        e = np.exp(weights[j, 0] * u + weights[j, 1] * v + weights[j, 2] - top)
        total += e
        if j == c:
            mine = e
    return mine / total


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def outward_direction(outline: np.ndarray, n: int, u: float, v: float) -> tuple[float, float]:
    """:func:`outward_directions` for one frame point and the first ``n`` rows of ``outline``."""
    best = np.inf
    away_x = 0.0
    away_y = 0.0
    top = -np.inf
    normal_x = 0.0
    normal_y = 0.0
    for i in range(n):
        ax = outline[i, 0]
        ay = outline[i, 1]
        j = i + 1 if i + 1 < n else 0
        ex = outline[j, 0] - ax
        ey = outline[j, 1] - ay
        length2 = ex * ex + ey * ey
        length = np.sqrt(length2)
        rx = u - ax
        ry = v - ay
        signed = (rx * ey - ry * ex) / length
        if signed > top:
            top = signed
            normal_x = ey / length
            normal_y = -ex / length
        t = min(max((rx * ex + ry * ey) / length2, 0.0), 1.0)
        ox = rx - t * ex
        oy = ry - t * ey
        d2 = ox * ox + oy * oy
        if d2 < best:
            best = d2
            away_x = ox
            away_y = oy
    if top > 0.0:
        norm = np.sqrt(away_x * away_x + away_y * away_y)
        return away_x / norm, away_y / norm
    return normal_x, normal_y


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def compass_probability(steepness: float, direction: int, dx: float, dy: float) -> float:
    """The compass softmax over a unit direction (dx east, dy north): p(direction) with
    direction 0 north, 1 south, 2 east, 3 west."""
    a = steepness * dy
    b = steepness * dx
    top = max(abs(a), abs(b))
    n = np.exp(a - top)
    s = np.exp(-a - top)
    e = np.exp(b - top)
    w = np.exp(-b - top)
    mine = n if direction == 0 else s if direction == 1 else e if direction == 2 else w
    p: float = mine / (n + s + e + w)
    return p
