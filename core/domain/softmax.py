"""Softmax likelihood models synthesised from a convex polygon, and the relations they answer.

Construction (Sweet & Ahmed 2016): for a convex polygon with M edges, class 0 (interior) has
zero weights and class i+1 has weights ``k * n_i`` and bias ``-k * d_i``, where ``n_i`` is
edge i's outward unit normal and ``n_i . x = d_i`` its line. Class i+1 beats the interior
exactly outside edge i, and two exterior classes split at the vertex they share, so the M+1
classes tile the plane along the polygon.

The model lives in coordinates centred on the polygon's centroid and scaled by the square
root of its area, so its steepness ``k`` is per sketch size: the same shape gives the same
probabilities wherever it is drawn and however large (in map coordinates, large or far-away
sketches would get sharper or flatter models).

Relations: Inside is the interior class and Near the interior class of a second model on the
polygon inflated by a margin proportional to its size. The compass relations are the exterior
mass times a four-class compass softmax over the bearing from the centroid, in the same frame:
``p(North | x) = (1 - p(Inside | x)) * p_compass(North | x)``. The paper labels whole exterior
classes with a direction instead (Monte Carlo auto-labelling); a class then answers for every
point it wins, so a hexagon's east edge class gave p(East) = 0.75 well east of it and a
diamond's classes 0.5 in every direction. The product keeps the M+1 class geometry and makes
every direction mean what an operator means by it, whatever the sketch's orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from harps.core.domain.geometry import centroid, inflate_convex, is_convex, signed_area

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
        return e / e.sum(axis=1, keepdims=True)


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


@dataclass(frozen=True)
class RelationModel:
    """The likelihood of every relation of one sketch: Inside, Near and the four compass directions."""

    classes: SoftmaxModel
    """The M+1 class model of the reduced polygon."""
    near: SoftmaxModel
    """The model of the inflated polygon, in the same frame: its interior class is Near."""
    compass_steepness: float
    """Steepness of the compass softmax per frame unit of distance from the centroid."""

    def probability(self, relation: int, points: np.ndarray) -> np.ndarray:
        """``p(relation holds | x)`` at map points (n,)."""
        if relation == INSIDE:
            return self.classes.probabilities(points)[:, 0]
        if relation == NEAR:
            return self.near.probabilities(points)[:, 0]
        if FIRST_COMPASS <= relation < len(RELATIONS):
            u = (np.asarray(points, dtype=np.float64).reshape(-1, 2) - self.classes.centre) / self.classes.scale
            logits = self.compass_steepness * (u @ COMPASS_DIRECTIONS.T)
            logits -= logits.max(axis=1, keepdims=True)
            e = np.exp(logits)
            compass = e[:, relation - FIRST_COMPASS] / e.sum(axis=1)
            return (1.0 - self.classes.probabilities(points)[:, 0]) * compass
        raise ValueError(f"unknown relation id {relation}")


def relation_model(
    polygon: np.ndarray, steepness: float, near_margin: float, compass_steepness: float
) -> RelationModel:
    """Relations of a convex polygon; ``near_margin`` is the inflation as a fraction of the sketch size."""
    centre = centroid(polygon)
    scale = math.sqrt(signed_area(polygon))
    classes = polygon_softmax(polygon, steepness, centre, scale)
    near = polygon_softmax(inflate_convex(polygon, near_margin * scale), steepness, centre, scale)
    return RelationModel(classes=classes, near=near, compass_steepness=float(compass_steepness))


@njit(cache=True, nogil=True, inline="always")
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


@njit(cache=True, nogil=True, inline="always")
def compass_probability(steepness: float, direction: int, u: float, v: float) -> float:
    """The compass softmax: p(direction | u, v) with direction 0 north, 1 south, 2 east, 3 west."""
    a = steepness * v
    b = steepness * u
    top = max(abs(a), abs(b))
    n = np.exp(a - top)
    s = np.exp(-a - top)
    e = np.exp(b - top)
    w = np.exp(-b - top)
    mine = n if direction == 0 else s if direction == 1 else e if direction == 2 else w
    return mine / (n + s + e + w)
