"""Character canvases for the map and the cameras, drawn with numpy and no UI library.

A :class:`Canvas` is three (rows, columns) arrays: a character, a foreground and a background
colour per cell (colours are ids into one :data:`PALETTE`, -1 for the terminal's default).
The widgets turn rows of it into Textual strips; tests and the benchmark read it directly.
:class:`Terrain` rasterises the scenario's true landmarks and roads once, so a frame is array
lookups rather than geometry.
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass

import numpy as np
from rich.cells import cell_len

from harps.core.domain.geometry import points_in_polygon
from harps.core.domain.scenario import Scenario
from harps.core.printable import visible

DEFAULT = -1
"""Colour id of the terminal's default colour."""
PALETTE: list[str] = []
"""Colour names (Rich colour names or #rrggbb) by id."""
_IDS: dict[str, int] = {}


def color(name: str) -> int:
    """The id of colour ``name`` (registered on first use)."""
    found = _IDS.get(name)
    if found is None:
        found = _IDS[name] = len(PALETTE)
        PALETTE.append(name)
    return found


HEAT_COLORS = ("#2b1055", "#3b2a8a", "#1f5fa8", "#138f8f", "#33a852", "#9bc53d", "#f2c12e", "#ff7f11")
"""Background ramp of the belief heatmap, lowest to highest probability."""
HEAT_IDS = tuple(color(c) for c in HEAT_COLORS)
ROAD = color("grey85")
CAMERA = color("bright_cyan")
DRONE = color("bright_magenta")
PATH = color("magenta")
PLAN = color("bright_white")
SKETCH = color("yellow")
DRAFT = color("dark_orange")
CURSOR_BG = color("white")
CURSOR_FG = color("black")
CAMERA_BG = color("cyan")
TARGET = color("bright_red")
DIM = color("grey42")
SKY = color("grey11")


@dataclass
class Canvas:
    """A grid of coloured characters."""

    chars: np.ndarray
    """(rows, columns) of one-character strings."""
    fg: np.ndarray
    """(rows, columns) colour ids."""
    bg: np.ndarray
    """(rows, columns) colour ids."""

    @classmethod
    def blank(cls, columns: int, rows: int, char: str = " ") -> Canvas:
        shape = (max(rows, 0), max(columns, 0))
        return cls(
            np.full(shape, char, dtype="<U1"),
            np.full(shape, DEFAULT, dtype=np.int16),
            np.full(shape, DEFAULT, dtype=np.int16),
        )

    @property
    def rows(self) -> int:
        return int(self.chars.shape[0])

    @property
    def columns(self) -> int:
        return int(self.chars.shape[1])

    def copy(self) -> Canvas:
        return Canvas(self.chars.copy(), self.fg.copy(), self.bg.copy())

    def put(self, column: int, row: int, char: str, fg: int | None = None, bg: int | None = None) -> None:
        """One cell (ignored off the canvas)."""
        if 0 <= row < self.rows and 0 <= column < self.columns:
            old = self.chars[row, column]
            if old == "" and column > 0:  # drawing over the right half of a wide character
                self.chars[row, column - 1] = " "
            elif not old.isascii() and cell_len(old) == 2 and column + 1 < self.columns:
                self.chars[row, column + 1] = " "  # ... or over its left half
            self.chars[row, column] = char
            if fg is not None:
                self.fg[row, column] = fg
            if bg is not None:
                self.bg[row, column] = bg

    def text(
        self,
        column: int,
        row: int,
        text: str,
        fg: int | None = None,
        bg: int | None = None,
        *,
        centred: bool = False,
    ) -> None:
        """A string from (column, row) rightwards, or centred on ``column``, clipped (drawn
        literally: no markup, control characters made visible).

        Characters are placed by their width on a terminal: a wide one (CJK, most emoji) takes
        two cells (the second holds "", so the row keeps its width) and a zero-width one, such as
        a combining accent left after NFC normalisation, is dropped.
        """
        shown = unicodedata.normalize("NFC", visible(text))
        c = column - cell_len(shown) // 2 if centred else column
        for ch in shown:
            width = cell_len(ch)
            if width == 0:
                continue
            if width == 2 and c + 1 >= self.columns:
                break  # half a wide character cannot be drawn
            self.put(c, row, ch, fg, bg)
            if width == 2:
                self.put(c + 1, row, "", fg, bg)
            c += width

    def row_text(self, row: int) -> str:
        """The characters of one row (for tests)."""
        return "".join(self.chars[row])


class Terrain:
    """The scenario's true landmarks and roads on a fine raster, for fast lookups."""

    def __init__(self, scenario: Scenario, cell_m: float = 5.0) -> None:
        self.scenario = scenario
        self.cell_m = cell_m
        area = scenario.area
        self.nx = max(1, int(math.ceil(area.width / cell_m)))
        self.ny = max(1, int(math.ceil(area.height / cell_m)))
        xs = (np.arange(self.nx) + 0.5) * cell_m
        ys = (np.arange(self.ny) + 0.5) * cell_m
        gx, gy = np.meshgrid(xs, ys)
        centres = np.column_stack([gx.ravel(), gy.ravel()])
        region = np.full(len(centres), -1, dtype=np.int16)
        for i, r in enumerate(scenario.regions):  # later regions are drawn over earlier ones
            if len(r.polygon) >= 3:
                region[points_in_polygon(centres, np.asarray(r.polygon, dtype=np.float64))] = i
        self.region = region.reshape(self.ny, self.nx)
        """Region index per raster cell (row 0 = the south edge), -1 for open ground."""
        self.textures = [visible(r.texture[:1]) or "." for r in scenario.regions]
        self.colors = np.array([color(r.color) for r in scenario.regions] or [DEFAULT], dtype=np.int16)
        self.road = self._road_mask(centres).reshape(self.ny, self.nx)
        """True where a road passes (within a few metres)."""

    def _road_mask(self, points: np.ndarray, width_m: float = 6.0) -> np.ndarray:
        nodes = self.scenario.node_array
        near = np.zeros(len(points), dtype=bool)
        for a, b in self.scenario.edge_array:
            p, q = nodes[a], nodes[b]
            d = q - p
            length2 = float(d @ d) or 1.0
            s = np.clip(((points - p) @ d) / length2, 0.0, 1.0)
            gap = points - (p + s[:, None] * d)
            near |= np.einsum("ij,ij->i", gap, gap) <= width_m * width_m
        return near

    def lookup(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(region index, on a road, inside the map) at positions ``x``, ``y`` (arrays of one shape)."""
        i = np.floor(np.asarray(x) / self.cell_m).astype(np.int64)
        j = np.floor(np.asarray(y) / self.cell_m).astype(np.int64)
        inside = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        ic, jc = np.clip(i, 0, self.nx - 1), np.clip(j, 0, self.ny - 1)
        return self.region[jc, ic], self.road[jc, ic] & inside, inside
