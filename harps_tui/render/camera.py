"""What a camera sees, drawn from the truth: the ground in perspective and the target if in view.

Columns sweep the camera's field of view left to right; rows below the horizon are ground at a
distance that grows geometrically towards the horizon (near at the bottom, the camera's range
at the top). Each ground cell shows the true terrain there (texture and colour), roads and the
map's edge; the target is drawn where it stands when it lies within the range and the field of
view. The robot never sees this: it is the operator's view of the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harps.core.domain.scenario import Camera, SensorConfig
from harps.render.canvas import DEFAULT, DIM, ROAD, SKY, TARGET, Canvas, Terrain

NEAR_M = 8.0
"""Distance of the bottom row of ground."""


@dataclass(frozen=True)
class View:
    """A camera's pose and optics."""

    x: float
    y: float
    heading_deg: float
    """Compass bearing of the view's centre."""
    fov_deg: float
    range_m: float


DRONE_CAMERA_SCALE = 2.0
"""The drone's camera shows twice the field and range of its detector: the operator, like the
paper's, can spot the target on the video before the automatic detection fires."""


def drone_view(x: float, y: float, heading_deg: float, sensor: SensorConfig) -> View:
    """The drone's own camera, looking along its flight."""
    return View(x, y, heading_deg, DRONE_CAMERA_SCALE * sensor.cone_deg, DRONE_CAMERA_SCALE * sensor.detect_m)


def camera_view(camera: Camera) -> View:
    """A scenario camera's view."""
    return View(camera.position[0], camera.position[1], camera.heading_deg, camera.fov_deg, camera.range_m)


def _bearing(dx: float, dy: float) -> float:
    return math.degrees(math.atan2(dx, dy)) % 360.0


def ground_distances(rows: int, range_m: float) -> tuple[int, np.ndarray]:
    """(horizon row, distance of each row from the horizon's next row to the bottom, far to near)."""
    horizon = min(max(1, rows // 4), rows - 1)  # a frame one row high is all horizon
    n = rows - horizon - 1
    if n <= 0:
        return horizon, np.zeros(0)
    k = np.arange(n)
    far = max(range_m, NEAR_M * 1.5)
    return horizon, far * (NEAR_M / far) ** (k / max(n - 1, 1))


def target_in_view(view: View, target: tuple[float, float] | None) -> float | None:
    """The target's distance when the camera sees it, else None."""
    if target is None:
        return None
    dx, dy = target[0] - view.x, target[1] - view.y
    distance = math.hypot(dx, dy)
    if distance > view.range_m:
        return None
    off = (_bearing(dx, dy) - view.heading_deg + 180.0) % 360.0 - 180.0
    return distance if abs(off) <= view.fov_deg / 2.0 else None


def render_view(terrain: Terrain, view: View, columns: int, rows: int, target: tuple[float, float] | None) -> Canvas:
    """The camera frame, ``columns`` x ``rows``."""
    canvas = Canvas.blank(columns, rows)
    if columns <= 0 or rows <= 0:
        return canvas
    horizon, distances = ground_distances(rows, view.range_m)
    canvas.bg[:horizon] = SKY
    offsets = (np.arange(columns) + 0.5) / columns - 0.5
    bearings = np.radians(view.heading_deg + offsets * view.fov_deg)
    if len(distances):
        d = distances[:, None]
        gx = view.x + d * np.sin(bearings)[None, :]
        gy = view.y + d * np.cos(bearings)[None, :]
        region, road, inside = terrain.lookup(gx, gy)
        textures = np.array(terrain.textures + [" "], dtype="<U1")
        sub = canvas.chars[horizon + 1 :]
        fg = canvas.fg[horizon + 1 :]
        sub[:] = "."
        fg[:] = DIM
        has = (region >= 0) & inside
        sub[has] = textures[region[has]]
        fg[has] = terrain.colors[region[has]]
        sub[road] = "="
        fg[road] = ROAD
        sub[~inside] = " "
    canvas.chars[horizon, :] = "─"
    canvas.fg[horizon, :] = DIM
    distance = target_in_view(view, target)
    if distance is not None and target is not None:
        off = (_bearing(target[0] - view.x, target[1] - view.y) - view.heading_deg + 180.0) % 360.0 - 180.0
        column = int((off / view.fov_deg + 0.5) * columns)
        row = horizon + 1 + (int(np.argmin(np.abs(distances - distance))) if len(distances) else 0)
        figure = ("o", "█") if distance > view.range_m / 3 else ("O", "█", "▀")
        for i, ch in enumerate(figure):
            canvas.put(column, row - len(figure) + 1 + i, ch, TARGET, DEFAULT)
    return canvas
