"""Names for places on the map that an operator can find: a landmark, or a part of the valley.

Road intersections have numbers only, which clash with the camera numbers on the map; a
destination is named by the scenario region it lies in or near, or else by its compass part
of the area, beside its node number.
"""

from __future__ import annotations

import math

from shapely.geometry import Point, Polygon

from harps.core.domain.scenario import Scenario

NEAR_M = 120.0
"""A place this close to a region's edge is "near" it."""
COMPASS = ("north", "north-east", "east", "south-east", "south", "south-west", "west", "north-west")


def place_name(scenario: Scenario, x: float, y: float) -> str:
    """ "in the Farm", "near the Lake", or "the valley's north-west" for the point (x, y)."""
    point = Point(x, y)
    best: tuple[float, str] | None = None
    for region in scenario.regions:
        if len(region.polygon) < 3:
            continue
        shape = Polygon(region.polygon)
        if shape.contains(point):
            centre = shape.centroid
            radius = math.sqrt(shape.area / math.pi)
            if point.distance(centre) < 0.35 * radius:  # a small region, or its middle: the name is enough
                return f"in the {region.name}"
            return f"in the {region.name}'s {_compass(point.x - centre.x, point.y - centre.y)}"
        gap = shape.exterior.distance(point)
        if gap <= NEAR_M and (best is None or gap < best[0]):
            best = (gap, region.name)
    if best is not None:
        return f"near the {best[1]}"
    area = scenario.area
    dx, dy = x - area.width / 2.0, y - area.height / 2.0
    if math.hypot(dx, dy) < 0.15 * min(area.width, area.height):
        return "the valley's centre"
    return f"the valley's {_compass(dx, dy)}"


def _compass(dx: float, dy: float) -> str:
    """The compass direction of the offset (dx east, dy north), in eight parts."""
    return COMPASS[int(((math.degrees(math.atan2(dx, dy)) % 360.0) + 22.5) // 45.0) % 8]


def node_place(scenario: Scenario, node: int) -> str:
    """Where intersection ``node`` lies, in :func:`place_name`'s words."""
    x, y = scenario.roads.nodes[int(node)]
    return place_name(scenario, float(x), float(y))
