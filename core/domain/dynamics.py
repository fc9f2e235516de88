"""Target and drone dynamics of the HARPS world, compiled, one simulated second (or less) at a time.

The state is one float64 vector (layout below), shared by the planner's simulations, the
filter's particles and the true world. The target is a hybrid system whose mode is part of
the state: on a road it drives along edges and picks a random next road at each
intersection; with a small probability per second it leaves the road and walks
to an off-road goal, then walks back to the nearest road point and drives on. Regions scale
the walking speed by a factor (0 = impassable: a walk never enters such a region, and a road
through one, a bridge, is never left there). Speeds are
drawn every simulated second (road N(20, 5), foot N(5, 1) by default), so the mean over time is
the configured mean; a speed held per road leg would average 1 / E[1 / v], 18.8 m/s. The true
world uses the true terrain's factors; the robot's model uses the operator's sketch metadata.

The drone flies straight from intersection to intersection (macro-actions to neighbours and
neighbours of neighbours); :mod:`harps.core.domain.flight` evaluates the sensor along the way.

Speed: every helper that takes the random generator is inlined (``inline="always"``), because
passing numba's Generator through each call layer of the per-second path cost far more than the
driving itself. The loops that call :func:`move_target` are
:func:`harps.core.pomdp.kernel.refcount_free` kernels, which keeps numba's reference counting of
the parameter arrays out of them (decision record 014).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

from harps.core.domain.geometry import point_in_polygon
from harps.core.domain.roadmap import RoadMap
from harps.core.domain.scenario import Area, TargetConfig
from harps.core.errors import SettingError
from harps.core.pomdp.kernel import refcount_free
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

# State vector layout.
TIME = 0  # simulated seconds since the trial started
DRONE_NODE, DRONE_X, DRONE_Y = 1, 2, 3  # the drone stands at an intersection between actions
TARGET_X, TARGET_Y = 4, 5
MODE = 6  # ROAD, FOOT (walking out to a goal) or RETURN (walking back to a road)
EDGE_FROM, EDGE_TO = 7, 8  # the road being driven (towards EDGE_TO); on RETURN the road walked to
SPEED = 9  # speed of the last second, m/s
GOAL_X, GOAL_Y = 10, 11  # where the walk goes
ZONES_NONE, ZONES_DETECTED, ZONES_CAPTURED = 12, 13, 14  # sensor zone seconds of the last flight
STATE_DIM = 15

ROAD, FOOT, RETURN = 0, 1, 2
MODE_NAMES = ("road", "foot", "returning")

_MAX_LEGS = 64  # edges crossed in one step at most (edges are at least 1 m long; speeds are tens of m/s)
_GOAL_TRIES = 8


class MotionParams(NamedTuple):
    """Arrays and constants of the target dynamics, as the compiled code reads them."""

    nodes: np.ndarray
    """(n, 2) intersection positions."""
    adj_start: np.ndarray
    """(n + 1,) CSR offsets into ``adj``."""
    adj: np.ndarray
    """Neighbour lists of all nodes, concatenated."""
    edges: np.ndarray
    """(m, 2) node ids of every road."""
    region_vertices: np.ndarray
    """(R, V, 2) polygons that change walking speed, padded."""
    region_sizes: np.ndarray
    """(R,) vertices used per polygon."""
    region_boxes: np.ndarray
    """(R, 4) bounding boxes x0, y0, x1, y1 for a quick reject."""
    region_factors: np.ndarray
    """(R,) walking speed factors (0 = impassable)."""
    road_speed_mean: float
    road_speed_sd: float
    foot_speed_mean: float
    foot_speed_sd: float
    min_speed: float
    leave_road_per_s: float
    foot_goal_min: float
    foot_goal_max: float
    width: float
    height: float


def motion_params(
    roads: RoadMap, target: TargetConfig, area: Area, polygons: Sequence[np.ndarray], factors: Sequence[float]
) -> MotionParams:
    """Target dynamics on ``roads`` with walking speed scaled by ``factors`` inside ``polygons``.

    The robot's model passes its sketches' metadata; the simulated world the true terrain.
    """
    vertices, sizes, boxes, fac = region_arrays(polygons, factors)
    t = target
    return MotionParams(
        nodes=roads.nodes,
        adj_start=roads.adj_start,
        adj=roads.adj,
        edges=roads.edges,
        region_vertices=vertices,
        region_sizes=sizes,
        region_boxes=boxes,
        region_factors=fac,
        road_speed_mean=float(t.road_speed_mean),
        road_speed_sd=float(t.road_speed_sd),
        foot_speed_mean=float(t.foot_speed_mean),
        foot_speed_sd=float(t.foot_speed_sd),
        min_speed=float(t.min_speed),
        leave_road_per_s=float(t.leave_road_per_s),
        foot_goal_min=float(t.foot_goal_min_m),
        foot_goal_max=float(t.foot_goal_max_m),
        width=float(area.width),
        height=float(area.height),
    )


def start_drone(states: np.ndarray, node: int, roads: RoadMap) -> None:
    """Put the drone at intersection ``node`` at time 0 in every row of ``states``."""
    states[:, TIME] = 0.0
    states[:, DRONE_NODE] = node
    states[:, DRONE_X], states[:, DRONE_Y] = roads.nodes[node]


def region_arrays(
    polygons: Sequence[np.ndarray], factors: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pack polygons and their speed factors for :class:`MotionParams` (empty arrays when none)."""
    count = len(polygons)
    width = max((len(p) for p in polygons), default=1)
    vertices = np.zeros((count, width, 2))
    sizes = np.zeros(count, dtype=np.int64)
    boxes = np.zeros((count, 4))
    for i, p in enumerate(polygons):
        p = np.asarray(p, dtype=np.float64)
        vertices[i, : len(p)] = p
        sizes[i] = len(p)
        boxes[i] = (p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max())
    return vertices, sizes, boxes, np.asarray(factors, dtype=np.float64).reshape(count)


@njit(cache=CACHE_KERNELS, nogil=True)
def speed_factor(mp: MotionParams, x: float, y: float) -> float:
    """The smallest walking speed factor of the regions containing (x, y); 1 outside all of them."""
    factor = 1.0
    for r in range(mp.region_sizes.shape[0]):
        box = mp.region_boxes[r]
        if x < box[0] or x > box[2] or y < box[1] or y > box[3]:
            continue
        if point_in_polygon(x, y, mp.region_vertices[r], mp.region_sizes[r]):
            factor = min(factor, mp.region_factors[r])
    return factor


@njit(cache=CACHE_KERNELS, nogil=True)
def _enters_barrier(mp: MotionParams, x0: float, y0: float, x1: float, y1: float) -> bool:
    """True when (x1, y1) lies in an impassable region that (x0, y0) is not in."""
    blocked = False
    for r in range(mp.region_sizes.shape[0]):
        if blocked or mp.region_factors[r] > 0.0:
            continue
        box = mp.region_boxes[r]
        if x1 < box[0] or x1 > box[2] or y1 < box[1] or y1 > box[3]:
            continue
        blocked = point_in_polygon(x1, y1, mp.region_vertices[r], mp.region_sizes[r]) and not point_in_polygon(
            x0, y0, mp.region_vertices[r], mp.region_sizes[r]
        )
    return blocked


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _draw_speed(mean: float, sd: float, lo: float, rng: np.random.Generator) -> float:
    return max(lo, mean + sd * rng.standard_normal())


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _pick_goal(mp: MotionParams, s: np.ndarray, rng: np.random.Generator) -> bool:
    """Set an off-road walking goal around the target; False when every try fell in a barrier or off the map."""
    x = s[TARGET_X]
    y = s[TARGET_Y]
    for _ in range(_GOAL_TRIES):
        angle = 2.0 * math.pi * rng.random()
        r = mp.foot_goal_min + (mp.foot_goal_max - mp.foot_goal_min) * rng.random()
        gx = min(max(x + r * math.cos(angle), 1.0), mp.width - 1.0)
        gy = min(max(y + r * math.sin(angle), 1.0), mp.height - 1.0)
        if speed_factor(mp, gx, gy) > 0.0:
            s[GOAL_X] = gx
            s[GOAL_Y] = gy
            return True
    return False


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _next_road(mp: MotionParams, s: np.ndarray, rng: np.random.Generator) -> None:
    """At intersection EDGE_TO: pick the next road at random, not back the way it came unless a dead end."""
    here = int(s[EDGE_TO])
    came = int(s[EDGE_FROM])
    lo = mp.adj_start[here]
    hi = mp.adj_start[here + 1]
    degree = hi - lo
    if degree == 1:
        nxt = mp.adj[lo]
    else:
        k = int(rng.random() * (degree - 1))
        if k >= degree - 1:
            k = degree - 2
        nxt = -1
        for j in range(lo, hi):
            if mp.adj[j] == came:
                continue
            if k == 0:
                nxt = mp.adj[j]
                break
            k -= 1
        if nxt < 0:  # the previous node appears twice in no simple graph; guard anyway
            nxt = mp.adj[lo]
    s[EDGE_FROM] = here
    s[EDGE_TO] = nxt
    s[SPEED] = _draw_speed(mp.road_speed_mean, mp.road_speed_sd, mp.min_speed, rng)


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _drive(mp: MotionParams, s: np.ndarray, distance: float, rng: np.random.Generator) -> None:
    """Drive ``distance`` metres along the roads, turning at intersections."""
    legs = 0
    arrived = False
    while not arrived:
        to = int(s[EDGE_TO])
        dx = mp.nodes[to, 0] - s[TARGET_X]
        dy = mp.nodes[to, 1] - s[TARGET_Y]
        left = math.sqrt(dx * dx + dy * dy)
        if distance < left or legs >= _MAX_LEGS:
            step = min(distance, left) / left if left > 0.0 else 0.0
            s[TARGET_X] += dx * step
            s[TARGET_Y] += dy * step
            arrived = True
        else:
            s[TARGET_X] = mp.nodes[to, 0]
            s[TARGET_Y] = mp.nodes[to, 1]
            distance -= left
            legs += 1
            _next_road(mp, s, rng)


@njit(cache=CACHE_KERNELS, nogil=True)
def nearest_road_point(mp: MotionParams, x: float, y: float) -> tuple[float, float, int]:
    """The closest point on any road to (x, y): (px, py, edge index)."""
    best = np.inf
    bx = x
    by = y
    be = 0
    for e in range(mp.edges.shape[0]):
        a = mp.edges[e, 0]
        b = mp.edges[e, 1]
        ax = mp.nodes[a, 0]
        ay = mp.nodes[a, 1]
        ex = mp.nodes[b, 0] - ax
        ey = mp.nodes[b, 1] - ay
        t = ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        px = ax + t * ex
        py = ay + t * ey
        d = (px - x) ** 2 + (py - y) ** 2
        if d < best:
            best = d
            bx = px
            by = py
            be = e
    return bx, by, be


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _walk(mp: MotionParams, s: np.ndarray, dt: float, rng: np.random.Generator) -> None:
    """Walk towards the goal for ``dt`` seconds; switch phase on arrival."""
    x = s[TARGET_X]
    y = s[TARGET_Y]
    factor = speed_factor(mp, x, y)
    if factor <= 0.0:
        # Inside an impassable region (one sketched around a walker, say): walk out at foot speed
        # rather than stand there for ever; a walk never enters one.
        factor = 1.0
    step = s[SPEED] * factor * dt
    dx = s[GOAL_X] - x
    dy = s[GOAL_Y] - y
    d = math.sqrt(dx * dx + dy * dy)
    arrived = d <= step
    if arrived:
        nx = s[GOAL_X]
        ny = s[GOAL_Y]
    else:
        nx = x + dx * (step / d)
        ny = y + dy * (step / d)
    if _enters_barrier(mp, x, y, nx, ny):
        # Blocked: wander somewhere else first (a walk back to the road tries again afterwards).
        if _pick_goal(mp, s, rng):
            s[MODE] = FOOT
    else:
        s[TARGET_X] = nx
        s[TARGET_Y] = ny
        if arrived and s[MODE] == FOOT:
            px, py, e = nearest_road_point(mp, nx, ny)
            s[GOAL_X] = px
            s[GOAL_Y] = py
            s[EDGE_FROM] = mp.edges[e, 0]
            s[EDGE_TO] = mp.edges[e, 1]
            s[MODE] = RETURN
        elif arrived:  # back on a road: drive on in a random direction
            if rng.random() < 0.5:
                a = s[EDGE_FROM]
                s[EDGE_FROM] = s[EDGE_TO]
                s[EDGE_TO] = a
            s[MODE] = ROAD
            s[SPEED] = _draw_speed(mp.road_speed_mean, mp.road_speed_sd, mp.min_speed, rng)


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def move_target(mp: MotionParams, s: np.ndarray, dt: float, rng: np.random.Generator) -> None:
    """Advance the target in state ``s`` by ``dt`` seconds (at most one second: the sub-step)."""
    walking = s[MODE] != ROAD
    if not walking:
        leave = mp.leave_road_per_s * dt
        # Nobody steps off a road where walking is impossible (a bridge over the river).
        if (
            leave > 0.0
            and rng.random() < leave
            and speed_factor(mp, s[TARGET_X], s[TARGET_Y]) > 0.0
            and _pick_goal(mp, s, rng)
        ):
            s[MODE] = FOOT
            s[SPEED] = _draw_speed(mp.foot_speed_mean, mp.foot_speed_sd, mp.min_speed, rng)
            walking = True
        else:
            s[SPEED] = _draw_speed(mp.road_speed_mean, mp.road_speed_sd, mp.min_speed, rng)
            _drive(mp, s, s[SPEED] * dt, rng)
    if walking:
        s[SPEED] = _draw_speed(mp.foot_speed_mean, mp.foot_speed_sd, mp.min_speed, rng)
        _walk(mp, s, dt, rng)


@refcount_free
def move_targets(mp: MotionParams, states: np.ndarray, dt: float, rng: np.random.Generator) -> None:
    """:func:`move_target` for every row of ``states`` (the filter's prediction step)."""
    for i in range(states.shape[0]):
        move_target(mp, states[i], dt, rng)


@refcount_free
def simulate_target(mp: MotionParams, s: np.ndarray, rng: np.random.Generator, path: np.ndarray, rows: int) -> None:
    """The target's path on the whole-second grid: ``path[k]`` is its state after ``k`` seconds
    from ``s``, for the first ``rows`` rows.

    This is how the simulated world moves the true target: second by second from the trial's
    start, with its own random stream, so the path does not depend on what the robot does. The
    planner draws such a path per simulated particle, so that every action it compares meets the
    same future target.
    """
    for j in range(s.shape[0]):  # element by element: a slice copy would allocate
        path[0, j] = s[j]
    for k in range(1, rows):
        for j in range(s.shape[0]):
            path[k, j] = path[k - 1, j]
        move_target(mp, path[k], 1.0, rng)


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def place_target(path: np.ndarray, rows: int, s: np.ndarray, t: float) -> None:
    """Write the target of ``path`` (its first ``rows`` rows) ``t`` seconds after its start into
    ``s``: position interpolated between the seconds around ``t``, the rest (mode, road, speed,
    goal) of the second it is moving in."""
    last = rows - 1
    k = min(int(math.floor(t)), last)
    f = t - k if k < last else 0.0
    after = k + 1 if f > 0.0 else k
    for j in range(TARGET_X, ZONES_NONE):
        s[j] = path[after, j]
    s[TARGET_X] = (1.0 - f) * path[k, TARGET_X] + f * path[after, TARGET_X]
    s[TARGET_Y] = (1.0 - f) * path[k, TARGET_Y] + f * path[after, TARGET_Y]


def sample_road_targets(
    mp: MotionParams,
    n: int,
    rng: np.random.Generator,
    avoid: tuple[float, float] | None = None,
    min_distance: float = 0.0,
) -> np.ndarray:
    """``n`` target states on the roads, uniform by length, driving in a random direction.

    With ``avoid``, positions closer than ``min_distance`` to it are drawn again (at most 100
    rounds; a scenario whose roads all lie that close is refused by the caller's validation).
    Only the target fields are set; the caller fills the drone and the time.
    """
    nodes, edges = mp.nodes, mp.edges
    lengths = np.linalg.norm(nodes[edges[:, 1]] - nodes[edges[:, 0]], axis=1)
    cdf = np.cumsum(lengths) / lengths.sum()
    states = np.zeros((n, STATE_DIM))
    todo = np.arange(n)
    for _ in range(1000):  # validation keeps 5% of the roads far enough: 0.95^1000 leaves no particle out
        e = np.minimum(np.searchsorted(cdf, rng.random(len(todo)), side="right"), len(edges) - 1)
        t = rng.random(len(todo))
        forward = rng.random(len(todo)) < 0.5
        a = np.where(forward, edges[e, 0], edges[e, 1])
        b = np.where(forward, edges[e, 1], edges[e, 0])
        pos = nodes[a] + t[:, None] * (nodes[b] - nodes[a])
        states[todo, TARGET_X] = pos[:, 0]
        states[todo, TARGET_Y] = pos[:, 1]
        states[todo, EDGE_FROM] = a
        states[todo, EDGE_TO] = b
        if avoid is None:
            break
        far = np.hypot(pos[:, 0] - avoid[0], pos[:, 1] - avoid[1]) >= min_distance
        todo = todo[~far]
        if len(todo) == 0:
            break
    else:
        raise SettingError(f"no road point lies {min_distance:g} m from {avoid}; lower target.min_start_distance_m")
    states[:, MODE] = ROAD
    states[:, SPEED] = np.maximum(mp.min_speed, rng.normal(mp.road_speed_mean, mp.road_speed_sd, n))
    return states
