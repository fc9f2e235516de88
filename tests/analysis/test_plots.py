"""The plots' layout: map labels never overlap one another, and legends sit beside or below the
data, never on it (checked on the rendered figures' boxes, in pixels)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from harps.analysis.metrics import belief_error
from harps.analysis.plots import (
    LABEL_BOX,
    belief_errors_figure,
    belief_figure,
    capture_times_figure,
    separate_labels,
    trajectory_figure,
)
from harps.analysis.session_log import load_session
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import BELIEF_ERROR_EVERY_S, TrialSpec, run_trial


@pytest.fixture(scope="module")
def sketched(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    """A trial whose operator sketches every 10 s on average: most landmarks carry a sketch label."""
    base = SessionConfig(human="sim")
    human = dataclasses.replace(base.human_model, sketch_interval_s=10.0)
    spec = TrialSpec(seed=5, session=dataclasses.replace(base, human_model=human).with_budget(simulations=200))
    path = tmp_path_factory.mktemp("plots") / "sketched.mcap"
    run_trial(spec, path)
    return load_session(path)


def _boxes(fig: Figure, texts: list[Text]) -> list[Bbox]:
    renderer = FigureCanvasAgg(fig).get_renderer()  # type: ignore[no-untyped-call]  # the Agg backend is unannotated
    return [t.get_window_extent(renderer) for t in texts]


def _map_labels(fig: Figure) -> list[Text]:
    return [t for t in fig.axes[0].texts if t.get_bbox_patch() is not None]


def _legend_clear_of_the_data(fig: Figure) -> bool:
    renderer = FigureCanvasAgg(fig).get_renderer()  # type: ignore[no-untyped-call]  # the Agg backend is unannotated
    legend = fig.axes[0].get_legend()
    return legend is not None and not any(
        legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer)) for ax in fig.axes
    )


def test_no_two_map_labels_overlap(sketched: dict[str, pd.DataFrame]) -> None:
    fig = trajectory_figure(sketched)
    labels = _map_labels(fig)
    assert len(labels) >= 10 + 5  # the ten regions and at least five sketches
    boxes = _boxes(fig, labels)
    assert not [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1 :] if a.overlaps(b)]
    assert _legend_clear_of_the_data(fig)


def test_labels_on_the_same_place_are_moved_apart() -> None:
    fig = Figure(figsize=(4, 4))
    ax = fig.add_subplot()
    ax.set(xlim=(0, 100), ylim=(0, 100))
    labels = [ax.text(50, 50, name, ha="center", va="center", bbox=LABEL_BOX) for name in ("Town", "Town", "Lake")]
    before = _boxes(fig, labels)
    assert before[0].overlaps(before[1])
    separate_labels(fig, ax, labels)
    after = _boxes(fig, labels)
    assert not [(a, b) for i, a in enumerate(after) for b in after[i + 1 :] if a.overlaps(b)]
    assert labels[0].get_position() == (50, 50)  # the first keeps its place


def test_the_belief_and_capture_time_legends_are_beside_the_data(sketched: dict[str, pd.DataFrame]) -> None:
    assert _legend_clear_of_the_data(belief_figure(sketched))
    trials = pd.DataFrame(
        {
            "captured": [True, False, True, True],
            "time_to_capture_s": [40.0, float("nan"), 90.0, 300.0],
            "duration_s": [40.0, 600.0, 90.0, 300.0],
        }
    )
    groups = pd.Series(["human", "human", "none", "none"])
    assert _legend_clear_of_the_data(capture_times_figure(trials, groups, "arms"))


def test_a_figure_is_returned_for_a_notebook_to_show(sketched: dict[str, pd.DataFrame]) -> None:
    """Jupyter shows a cell's value by its ``_repr_png_``: figures made without pyplot need one."""
    fig = trajectory_figure(sketched)
    assert isinstance(fig, Figure)
    assert fig.axes[0].get_title().startswith("sketched: trajectory")
    assert fig._repr_png_().startswith(b"\x89PNG\r\n\x1a\n")


def test_a_trials_belief_error_samples_match_its_log(tmp_path: Path) -> None:
    spec = TrialSpec(seed=4, session=SessionConfig(human="sim").with_budget(simulations=100, particles=1000))
    summary = run_trial(spec, tmp_path / "t.mcap")
    frames = load_session(tmp_path / "t.mcap")
    error = belief_error(frames)
    seconds = error[frames["harps/belief"]["update"] == "second"]
    expected = [
        float(seconds[seconds.index >= k * BELIEF_ERROR_EVERY_S].iloc[0]) for k in range(len(summary.belief_error_m))
    ]
    assert list(summary.belief_error_m) == pytest.approx(expected, abs=1e-9)
    assert len(summary.belief_error_m) == int(summary.duration_s // BELIEF_ERROR_EVERY_S) + 1


def test_a_belief_error_curve_is_drawn_while_three_trials_still_search() -> None:
    errors = {"long": [[100.0] * 30, [200.0] * 30, [300.0] * 30, [400.0] * 5], "short": [[50.0] * 3, [60.0] * 3]}
    fig = belief_errors_figure(errors, 10.0, "x")
    (line,) = fig.axes[0].get_lines()  # "short" never has three trials at once
    x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    assert x.tolist() == [10.0 * k for k in range(30)]
    assert y[:5].tolist() == [250.0] * 5
    assert y[5:].tolist() == [200.0] * 25
    assert line.get_label() == "long (4)"
