"""The camera frame at every size the layout can give it, down to a single row."""

from __future__ import annotations

import pytest

from harps.core.domain.scenario import load_scenario
from harps.render.camera import camera_view, render_view
from harps.render.canvas import Terrain

SCENARIO = load_scenario("default")


@pytest.mark.parametrize(("columns", "rows"), [(34, 1), (34, 2), (34, 3), (1, 1), (60, 12), (0, 5), (5, 0)])
def test_a_camera_frame_of_any_size_draws_without_error(columns: int, rows: int) -> None:
    view = camera_view(SCENARIO.cameras[0])
    target = (view.x, view.y - 100.0)  # straight ahead of the town camera, which looks south
    terrain = Terrain(SCENARIO)
    canvas = render_view(terrain, view, columns, rows, target)
    assert canvas.chars.shape == (max(rows, 0), max(columns, 0))
    if rows >= 1 and columns >= 1:
        assert "─" in render_view(terrain, view, columns, rows, None).chars  # the horizon is always drawn
