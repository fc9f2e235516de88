"""The operator's overhead map as a :class:`~harps.render.canvas.Canvas`: terrain, roads, cameras,
sketches, the drone and its path, the planned move, the belief heatmap and the cursor.

North is up. A terminal cell is about twice as tall as it is wide, so a row covers twice the
metres of a column (:class:`Projection`). The layers that never change (terrain, roads,
cameras) are drawn once per size; a frame copies them and draws the rest on top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from rich.cells import cell_len

from harps.core.domain.codebook import camera_view
from harps.core.domain.scenario import Area, Scenario
from harps.render.canvas import (
    CAMERA,
    CAMERA_BG,
    CURSOR_BG,
    CURSOR_FG,
    DEFAULT,
    DIM,
    DRAFT,
    DRONE,
    HEAT_IDS,
    PATH,
    PLAN,
    ROAD,
    SKETCH,
    TARGET,
    Canvas,
    Terrain,
)

ARROWS = "↑↗→↘↓↙←↖"
"""The drone's glyph by heading, in 45-degree steps clockwise from north."""
HEAT_FLOOR = 0.02
"""Cells below this fraction of the hottest cell are left uncoloured (the map stays readable)."""


@dataclass(frozen=True)
class Projection:
    """Map metres <-> cells of a canvas of ``columns`` x ``rows``, the whole area in view, centred."""

    area: Area
    columns: int
    rows: int

    @property
    def m_per_column(self) -> float:
        return max(self.area.width / max(self.columns, 1), self.area.height / max(2 * self.rows, 1))

    @property
    def m_per_row(self) -> float:
        return 2.0 * self.m_per_column

    @property
    def _offset(self) -> tuple[float, float]:
        used_c = self.area.width / self.m_per_column
        used_r = self.area.height / self.m_per_row
        return (self.columns - used_c) / 2.0, (self.rows - used_r) / 2.0

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(column, row) of map point (x, y); row 0 is the north edge."""
        oc, orow = self._offset
        return int(math.floor(oc + x / self.m_per_column)), int(
            math.floor(orow + (self.area.height - y) / self.m_per_row)
        )

    def point(self, column: int, row: int) -> tuple[float, float]:
        """Map point at the centre of a cell."""
        oc, orow = self._offset
        return (column + 0.5 - oc) * self.m_per_column, self.area.height - (row + 0.5 - orow) * self.m_per_row

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Map x and y of every cell centre, (rows, columns) each."""
        oc, orow = self._offset
        cols = (np.arange(self.columns) + 0.5 - oc) * self.m_per_column
        rows = self.area.height - (np.arange(self.rows) + 0.5 - orow) * self.m_per_row
        return np.meshgrid(cols, rows)

    def scale_bar(self, max_columns: int = 12) -> str:
        """A scale bar of a round length, e.g. "├────────┤ 100 m"."""
        for metres in (1000, 500, 250, 200, 100, 50, 25, 10):
            cols = int(round(metres / self.m_per_column))
            if 3 <= cols <= max_columns:
                return "├" + "─" * (cols - 2) + f"┤ {metres} m"
        return f"1 column = {self.m_per_column:.0f} m"


@dataclass
class MapState:
    """What the map shows besides the fixed layers."""

    drone: tuple[float, float, float]
    """x, y, heading in degrees clockwise from north."""
    trail: list[tuple[float, float]] = field(default_factory=list)
    destination: tuple[float, float] | None = None
    """Where the current action flies to."""
    sketches: list[tuple[str, np.ndarray]] = field(default_factory=list)
    """(label, reduced polygon vertices (k, 2))."""
    draft: list[tuple[float, float]] = field(default_factory=list)
    """Vertices of the sketch being drawn."""
    heat: np.ndarray | None = None
    """(rows, columns) belief probabilities per cell, or None to hide the heatmap."""
    cursor: tuple[int, int] | None = None
    """(column, row) of the pointing cursor, or None."""
    target_path: list[tuple[float, float]] = field(default_factory=list)
    """The target's true path so far (replay's truth view; the live operator never sees it)."""
    target: tuple[float, float] | None = None
    """The target's true position (replay's truth view)."""
    camera: int = 0
    """The camera shown beside the map (1-based; 0 is the drone's own): its field of view is drawn."""


def _line_cells(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells on the segment a-b (inclusive), one per step of the longer axis."""
    (c0, r0), (c1, r1) = a, b
    n = max(abs(c1 - c0), abs(r1 - r0), 1)
    return [(int(round(c0 + (c1 - c0) * k / n)), int(round(r0 + (r1 - r0) * k / n))) for k in range(n + 1)]


def _road_glyph(dc: float, dr: float) -> str:
    angle = math.degrees(math.atan2(-dr * 2.0, dc)) % 180.0  # screen rows are twice as tall
    if angle < 22.5 or angle >= 157.5:
        return "─"
    if angle < 67.5:
        return "╱"
    if angle < 112.5:
        return "│"
    return "╲"


class MapPainter:
    """Draws map frames of any size for one scenario."""

    def __init__(self, scenario: Scenario, terrain: Terrain | None = None) -> None:
        self.scenario = scenario
        self.terrain = terrain or Terrain(scenario)
        self._static: dict[tuple[int, int], Canvas] = {}

    def projection(self, columns: int, rows: int) -> Projection:
        return Projection(self.scenario.area, columns, rows)

    def static(self, columns: int, rows: int) -> Canvas:
        """Terrain, roads, intersections and cameras at this size (cached)."""
        key = (columns, rows)
        if key not in self._static:
            self._static = {key: self._draw_static(self.projection(columns, rows))}
        return self._static[key]

    def _draw_static(self, proj: Projection) -> Canvas:
        canvas = Canvas.blank(proj.columns, proj.rows)
        x, y = proj.centres()
        region, _, inside = self.terrain.lookup(x, y)
        textures = np.array(self.terrain.textures + [" "], dtype="<U1")
        has = (region >= 0) & inside
        canvas.chars[has] = textures[region[has]]
        canvas.fg[has] = self.terrain.colors[region[has]]
        canvas.chars[~inside] = " "
        nodes = self.scenario.node_array
        for a, b in self.scenario.edge_array:
            ca, cb = proj.cell(*nodes[a]), proj.cell(*nodes[b])
            glyph = _road_glyph(cb[0] - ca[0], cb[1] - ca[1])
            for c, r in _line_cells(ca, cb):
                canvas.put(c, r, glyph, ROAD)
        for x0, y0 in nodes:
            canvas.put(*proj.cell(x0, y0), "┼", ROAD)
        for i, cam in enumerate(self.scenario.cameras, start=1):
            canvas.put(*proj.cell(*cam.position), str(i)[-1], CAMERA)
        return canvas

    def frame(self, columns: int, rows: int, state: MapState) -> Canvas:
        """One frame: the fixed layers with the heatmap, sketches, path, plan, drone and cursor on top."""
        proj = self.projection(columns, rows)
        canvas = self.static(columns, rows).copy()
        if state.heat is not None and state.heat.shape == (rows, columns):
            _paint_heat(canvas, state.heat)
        for label, vertices in state.sketches:
            _polygon(canvas, proj, [tuple(v) for v in vertices], SKETCH, "•")
            cx, cy = np.asarray(vertices).mean(axis=0)
            c, r = proj.cell(cx, cy)
            canvas.text(c, r, label, SKETCH, centred=True)
        if 0 < state.camera <= len(self.scenario.cameras):
            cam = self.scenario.cameras[state.camera - 1]
            view = [(float(x), float(y)) for x, y in camera_view(cam)]  # what it can show, dotted
            _polygon(canvas, proj, view, CAMERA, ":", edge=":")
            canvas.put(*proj.cell(*cam.position), str(state.camera)[-1], CURSOR_FG, CAMERA_BG)
        if state.draft:
            _polygon(canvas, proj, state.draft, DRAFT, "+", closed=False)
        for x, y in state.trail:
            c, r = proj.cell(x, y)
            if canvas.chars[r % max(rows, 1), c % max(columns, 1)] not in ARROWS:
                canvas.put(c, r, "·", PATH)
        for x, y in state.target_path:
            canvas.put(*proj.cell(x, y), "•", TARGET)
        if state.target is not None:
            canvas.put(*proj.cell(*state.target), "◆", TARGET)
        dx, dy, heading = state.drone
        if state.destination is not None:
            for c, r in _line_cells(proj.cell(dx, dy), proj.cell(*state.destination))[1:-1]:
                canvas.put(c, r, "∙", PLAN)
            canvas.put(*proj.cell(*state.destination), "◎", PLAN)
        canvas.put(*proj.cell(dx, dy), ARROWS[int(((heading % 360.0) + 22.5) // 45.0) % 8], DRONE)
        if state.cursor is not None:
            c, r = state.cursor
            under = str(canvas.chars[r % max(rows, 1), c % max(columns, 1)])
            canvas.put(c, r, "✛" if under in (" ", "") or cell_len(under) != 1 else under, CURSOR_FG, CURSOR_BG)
        return canvas


def _polygon(
    canvas: Canvas,
    proj: Projection,
    points: list[tuple[float, float]],
    fg: int,
    vertex: str,
    closed: bool = True,
    edge: str = "·",
) -> None:
    cells = [proj.cell(x, y) for x, y in points]
    ends = cells[1:] + cells[:1] if closed and len(cells) > 2 else cells[1:]  # closed: the last joins the first
    pairs = list(zip(cells, ends, strict=False))
    for a, b in pairs:
        for c, r in _line_cells(a, b):
            canvas.put(c, r, edge, fg)
    for c, r in cells:
        canvas.put(c, r, vertex, fg)


def _paint_heat(canvas: Canvas, heat: np.ndarray) -> None:
    top = float(heat.max())
    if top <= 0:
        return
    level = heat / top
    shown = level >= HEAT_FLOOR
    index = np.minimum((level * len(HEAT_IDS)).astype(np.int64), len(HEAT_IDS) - 1)
    canvas.bg[shown] = np.asarray(HEAT_IDS, dtype=np.int16)[index[shown]]
    # Keep every glyph readable on the coloured background.
    canvas.fg[shown & (canvas.fg == DEFAULT)] = DIM


def grid_cells(proj: Projection, grid: np.ndarray, cell_m: float) -> np.ndarray:
    """A logged belief grid ((rows, columns) probabilities, row 0 the south edge, square cells of
    ``cell_m``) sampled at the map's cells, (rows, columns) of the map."""
    x, y = proj.centres()
    i = np.clip(np.floor(x / cell_m).astype(np.int64), 0, grid.shape[1] - 1)
    j = np.clip(np.floor(y / cell_m).astype(np.int64), 0, grid.shape[0] - 1)
    inside = (x >= 0) & (y >= 0) & (x <= proj.area.width) & (y <= proj.area.height)
    return np.where(inside, grid[j, i], 0.0)


def heat_cells(proj: Projection, xy: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The belief's probability per map cell, (rows, columns)."""
    oc, orow = proj._offset
    cols = oc + xy[:, 0] / proj.m_per_column
    rows = orow + (proj.area.height - xy[:, 1]) / proj.m_per_row
    hist, _, _ = np.histogram2d(
        rows, cols, bins=[proj.rows, proj.columns], range=[[0, proj.rows], [0, proj.columns]], weights=weights
    )
    return hist
