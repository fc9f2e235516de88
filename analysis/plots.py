"""PNG plots of one trial: the map with the flight and the target, and the belief's spread over time.

Figures are drawn on :class:`matplotlib.figure.Figure` directly, never through ``pyplot``: no
backend is chosen, no GUI can open and nothing global changes (PNG output uses Agg), so plotting
is safe inside the console process and from worker threads.
"""

from __future__ import annotations

import functools
import io
import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import font_manager, rcParams
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.ft2font import FT2Font
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from rich.color import Color, ColorParseError

from harps.analysis.accuracy import sketch_polygons
from harps.analysis.metrics import belief_error, outcome, trial_metrics
from harps.analysis.statistics import kaplan_meier
from harps.core.domain.geometry import centroid
from harps.core.domain.scenario import Scenario, load_scenario
from harps.core.errors import ConfigError
from harps.core.mission.asking import CLOSED_OUTCOMES, outcome_phrase

FEW_TRIALS = 30
"""Up to this many trials in a group, a plot shows each one, not only the curve through them."""
DPI = 110
STILL_SEARCHING = 3
"""The fewest trials a group's belief-error curve is drawn over at any time."""


class NotebookFigure(Figure):
    """A figure that Jupyter shows as a PNG when a cell returns it, with no pyplot and no backend
    (matplotlib's inline display only covers figures made through pyplot)."""

    def _repr_png_(self) -> bytes:
        buffer = io.BytesIO()
        self.savefig(buffer, format="png")
        return buffer.getvalue()


def _mpl_color(name: str, fallback: str = "#9e9e9e") -> str:
    """A scenario colour (a Rich colour name like ``dark_olive_green3`` or ``#rrggbb``) as ``#rrggbb``."""
    try:
        return Color.parse(name).get_truecolor().hex
    except ColorParseError:
        return fallback


def _title(metrics: dict[str, Any], what: str) -> str:
    return literal(f"{metrics['session']}: {what}, {outcome(metrics)}")


@functools.cache
def _font_characters() -> frozenset[int]:
    """Code points the plots' font can draw (matplotlib's default sans-serif)."""
    path = font_manager.findfont(font_manager.FontProperties(family=rcParams["font.family"]))
    return frozenset(FT2Font(path).get_charmap())


def literal(text: str) -> str:
    """``text`` as the plot should show it, literally: "$" escaped so no mathtext is parsed, and
    every character the font cannot draw (emoji, CJK, controls) as "?" rather than a warning and a box."""
    drawable = _font_characters()
    shown = "".join(ch if ord(ch) in drawable and ch.isprintable() else "?" for ch in str(text))
    return shown.replace("$", r"\$")


def load_map(frames: dict[str, pd.DataFrame], scenario: Scenario | str | None = None) -> tuple[Scenario | None, str]:
    """The scenario to draw (given, named, or the one in the log's metadata) and "" — or None and why not."""
    if isinstance(scenario, Scenario):
        return scenario, ""
    name = scenario if scenario is not None else frames["session"]["scenario"].iloc[0]
    if not name:
        return None, "the log names no scenario"
    try:
        return load_scenario(name), ""
    except (ConfigError, OSError) as exc:
        return None, f"scenario {name!r} cannot be loaded: {exc}"


LABEL_BOX = {"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.7}
"""A light box under map labels, so a road or a path crossing one does not strike it through."""


def _draw_map(ax: Axes, scenario: Scenario) -> list[Text]:
    """Regions lightly filled, then the roads over them; the region labels drawn."""
    labels = []
    for region in scenario.regions:
        if len(region.polygon) < 3:
            continue
        xy = np.asarray(region.polygon, dtype=float)
        color = _mpl_color(region.color)
        ax.fill(xy[:, 0], xy[:, 1], color=color, alpha=0.25, linewidth=0.8, edgecolor=color, zorder=1)
        cx, cy = xy.mean(axis=0)
        labels.append(_map_label(ax, cx, cy, region.name, fontsize=7, color="#555555", va="center", zorder=3))
    nodes = scenario.node_array
    for a, b in scenario.edge_array:
        ax.plot(*nodes[[a, b]].T, color="#8a8a8a", linewidth=1.2, zorder=2, solid_capstyle="round")
    return labels


def _map_label(ax: Axes, x: float, y: float, text: str, **style: Any) -> Text:
    """A label on the map, centred on (x, y), on :data:`LABEL_BOX`, for :func:`separate_labels`."""
    return ax.text(x, y, literal(text), ha="center", bbox=LABEL_BOX, **style)


def _overlaps(box: Bbox, others: list[Bbox]) -> bool:
    return any(box.overlaps(other) for other in others)


def separate_labels(fig: Figure, ax: Axes, labels: list[Text], tries: int = 12) -> None:
    """Move each label of ``ax`` that overlaps one placed before it down (then up) by steps of its own
    height until it overlaps none, in the order given (earlier labels keep their places)."""
    renderer = FigureCanvasAgg(fig).get_renderer()  # type: ignore[no-untyped-call]  # the Agg backend is unannotated
    placed: list[Bbox] = []
    for label in labels:
        box = label.get_window_extent(renderer).expanded(1.05, 1.1)
        if _overlaps(box, placed):
            x, y = label.get_position()
            to_data = ax.transData.inverted()
            step = to_data.transform((0.0, box.height))[1] - to_data.transform((0.0, 0.0))[1]
            for k in range(1, tries + 1):
                dy = step * ((k + 1) // 2) * (-1 if k % 2 else 1)  # down one, up one, down two, ...
                label.set_position((x, y + dy))
                box = label.get_window_extent(renderer).expanded(1.05, 1.1)
                if not _overlaps(box, placed):
                    break
            else:
                label.set_position((x, y))
                box = label.get_window_extent(renderer)
        placed.append(box)


TIME_MAP = "viridis"
"""Colour map of simulated time along the paths (dark early, yellow late)."""
ARROW_EVERY_S = 45.0
"""Simulated seconds between two direction arrows on a path."""


def _timed_path(
    ax: Axes, track: pd.DataFrame, xs: str, ys: str, style: str, label: str, norm: Normalize
) -> LineCollection | None:
    """A path coloured by simulated time, with arrows every :data:`ARROW_EVERY_S` showing the way
    it went and start (o) and end (s) markers; the legend gets the line style and both markers."""
    t = track.index.to_numpy(dtype=float)
    x, y = track[xs].to_numpy(dtype=float), track[ys].to_numpy(dtype=float)
    points = np.stack([x, y], axis=1)
    segments = np.stack([points[:-1], points[1:]], axis=1)
    lines = LineCollection(
        list(segments), cmap=TIME_MAP, norm=norm, linewidths=1.6 if style == "-" else 1.3, linestyles=style, zorder=6
    )
    lines.set_array(t[:-1])
    ax.add_collection(lines)
    cmap = lines.get_cmap()
    for when in np.arange(ARROW_EVERY_S / 2, t[-1], ARROW_EVERY_S):
        i = int(np.searchsorted(t, when))
        if 0 < i < len(t) and np.hypot(x[i] - x[i - 1], y[i] - y[i - 1]) > 0.5:
            ax.annotate(
                "", xy=(x[i], y[i]), xytext=(x[i - 1], y[i - 1]), zorder=7,
                arrowprops={"arrowstyle": "-|>", "color": cmap(norm(t[i])), "lw": 1.2, "mutation_scale": 11},
            )  # fmt: skip
    ax.plot([], [], color="#555555", linestyle=style, label=label)  # the legend entry of the style
    ax.plot(x[0], y[0], "o", color=cmap(norm(t[0])), markeredgecolor="black", markersize=6, zorder=8,
            label=f"{label}: start")  # fmt: skip
    ax.plot(x[-1], y[-1], "s", color=cmap(norm(t[-1])), markeredgecolor="black", markersize=6, zorder=8,
            label=f"{label}: end")  # fmt: skip
    return lines


def plot_trajectory(frames: dict[str, pd.DataFrame], scenario: Scenario | str | None, path: str | Path) -> Path:
    """:func:`trajectory_figure` as a PNG at ``path``."""
    return _save(trajectory_figure(frames, scenario), path)


def trajectory_figure(frames: dict[str, pd.DataFrame], scenario: Scenario | str | None = None) -> NotebookFigure:
    """The map (roads, true landmarks lightly filled), the sketches (reduced polygons, labelled), the drone's
    path and the target's true path (coloured by simulated time, with direction arrows and start
    and end markers) and the capture point; labels that would overlap are moved apart, and the
    legend sits below the map. A Jupyter cell shows the returned figure inline.

    ``scenario``: a loaded scenario, a name or path for :func:`~harps.core.domain.scenario.load_scenario`, or None for
    the one the log's metadata names. A map that cannot be loaded is left out and the title says why not.
    """
    m = trial_metrics(frames)
    scenario, why_not = load_map(frames, scenario)
    fig = NotebookFigure(figsize=(7.0, 8.2), dpi=DPI)
    ax = fig.add_subplot()
    labels: list[Text] = []
    if scenario is not None:
        labels += _draw_map(ax, scenario)
        ax.set_xlim(0, scenario.area.width)
        ax.set_ylim(0, scenario.area.height)
    for label, versions in sketch_polygons(frames["harps/sketch"]).items():
        polygon = versions[-1][1]
        ring = np.vstack([polygon, polygon[:1]])  # closed for drawing only
        ax.plot(ring[:, 0], ring[:, 1], color="#e69500", linewidth=1.6, linestyle="--", zorder=4)
        cx, cy = centroid(polygon)
        original = frames["harps/sketch"]["label"][frames["harps/sketch"]["label"].str.casefold() == label].iloc[-1]
        # just below the centre: the true landmark's own name sits on the centre of the same place
        labels.append(
            _map_label(ax, cx, cy - 12.0, original, fontsize=8, color="#b36b00", va="top", weight="bold", zorder=5)
        )
    drone, truth = frames["harps/drone"], frames["harps/truth"]
    limit = max(m["duration_s"] if not math.isnan(m["duration_s"]) else 0.0, 1.0)
    norm = Normalize(0.0, limit)
    shown = None
    for track, xs, ys, style, label in (
        (drone, "x", "y", "-", "drone"),
        (truth, "target_x", "target_y", ":", "target (true)"),
    ):
        if len(track) >= 2:
            shown = _timed_path(ax, track, xs, ys, style, label, norm) or shown
    if shown is not None:  # time by colour along both paths
        bar = fig.colorbar(shown, ax=ax, fraction=0.04, pad=0.02)
        bar.set_label("simulated time (s)", fontsize=8)
    if m["captured"] and len(truth):
        at = truth.loc[truth.index <= m["time_to_capture_s"]].iloc[-1]
        ax.plot(
            at["target_x"],
            at["target_y"],
            "*",
            color="#2e7d32",
            markersize=16,
            markeredgecolor="black",
            label=f"capture ({m['time_to_capture_s']:.0f} s)",
            zorder=8,
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    # Wrapped first, then each line made literal: a line cut inside an escaped "\$" would leave a bare "$".
    lines = textwrap.wrap(f"(no map: {why_not})", 90) if why_not else []
    note = "".join("\n" + literal(line) for line in lines)
    ax.set_title(_title(m, "trajectory") + note, fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        # below the map, so it hides none of it
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncols=3, fontsize=8, frameon=False)
    fig.tight_layout()
    separate_labels(fig, ax, labels)
    return fig


def plot_belief_spread(frames: dict[str, pd.DataFrame], path: str | Path) -> Path:
    """:func:`belief_figure` as a PNG at ``path``."""
    return _save(belief_figure(frames), path)


def belief_figure(frames: dict[str, pd.DataFrame]) -> NotebookFigure:
    """The belief's spread (``spread_m``) over simulated time, with decisions as faint lines and answers
    (Yes, No, Null) and statements marked on the curve, and below it the belief's error (the
    distance from its mean to the true target, :func:`~harps.analysis.metrics.belief_error`); the
    legend sits right of the curves, so it hides none of them."""
    m = trial_metrics(frames)
    fig = NotebookFigure(figsize=(9.4, 5.6), dpi=DPI)
    ax, below = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    belief = frames["harps/belief"]
    times = belief.index.to_numpy(dtype=float)
    spread = belief["spread_m"].to_numpy(dtype=float)
    ax.plot(times, spread, color="#1f5fbf", linewidth=1.3, label="spread (m)")

    def on_curve(ts: np.ndarray) -> np.ndarray:
        # Events need not coincide with an update: place them on the curve by interpolation.
        return np.interp(ts, times, spread) if len(times) else np.zeros_like(ts)

    for i, t in enumerate(frames["harps/decision"].index):
        ax.axvline(float(t), color="#b0b0b0", linewidth=0.6, zorder=0, label="decision" if i == 0 else None)
    answers = frames["harps/answer"]
    styles = {
        "yes": ("^", "#2e7d32", "answer yes"),
        "no": ("v", "#c62828", "answer no"),
        "dont_know": ("o", "#f9a825", "don't know"),
        "no_answer": ("x", "#757575", "no answer in time"),
        "unavailable": ("x", "#b0bec5", "operator unavailable"),
        **{o: ("+", "#9e9e9e", outcome_phrase(o)) for o in CLOSED_OUTCOMES},
    }
    for value, (marker, color, label) in styles.items():
        ts = answers.index[answers["answer"] == value].to_numpy(dtype=float)
        if len(ts):
            ax.plot(ts, on_curve(ts), marker, color=color, markersize=7, linestyle="none", label=label, zorder=3)
    ts = frames["harps/statement"].index.to_numpy(dtype=float)
    if len(ts):
        ax.plot(ts, on_curve(ts), "D", color="#7b1fa2", markersize=5, linestyle="none", label="statement", zorder=3)
    if m["captured"]:
        ax.axvline(m["time_to_capture_s"], color="#2e7d32", linewidth=1.2, linestyle="--", label="capture")
    ax.set_ylabel("belief spread (m)")
    ax.set_ylim(bottom=0)
    error = belief_error(frames)
    if len(error):
        below.plot(error.index.to_numpy(dtype=float), error.to_numpy(), color="#c62828", linewidth=1.2)
    if m["captured"]:
        below.axvline(m["time_to_capture_s"], color="#2e7d32", linewidth=1.2, linestyle="--")
    below.set_ylabel("error: belief mean\nto true target (m)", fontsize=9)
    below.set_xlabel("simulated time (s)")
    below.set_ylim(bottom=0)
    if not math.isnan(m["duration_s"]):
        ax.set_xlim(0, max(m["duration_s"], times.max() if len(times) else 0.0) or 1.0)
    ax.set_title(_title(m, "belief spread"), fontsize=10)
    _legend_beside(ax)
    fig.tight_layout()
    return fig


def plot_capture_times(trials: pd.DataFrame, groups: pd.Series, path: str | Path, title: str) -> Path:
    """:func:`capture_times_figure` as a PNG at ``path``."""
    return _save(capture_times_figure(trials, groups, title), path)


def capture_times_figure(trials: pd.DataFrame, groups: pd.Series, title: str) -> NotebookFigure:
    """Kaplan-Meier curves of the capture probability over simulated time, one per group (the
    labels in ``groups``, aligned with ``trials``, in their first order), the legend right of them.

    ``trials`` has ``captured``, ``time_to_capture_s`` and ``duration_s``. A timed-out trial
    counts as not captured up to its end (censored, marked ``|``) instead of being left out;
    with few trials every capture is a dot."""
    fig = NotebookFigure(figsize=(8.6, 4.5), dpi=DPI)
    ax = fig.add_subplot()
    labels = list(dict.fromkeys(groups))
    for label in labels:
        rows = trials[(groups == label).to_numpy()]
        captured = rows["captured"].astype(bool).to_numpy()
        ends = np.where(captured, rows["time_to_capture_s"].to_numpy(float), rows["duration_s"].to_numpy(float))
        if not len(ends):
            continue
        t, survival = kaplan_meier(ends, captured)
        last = float(np.nanmax(ends))
        (line,) = ax.step(
            np.append(t, last), 1.0 - np.append(survival, survival[-1]), where="post", label=literal(label)
        )
        censored = ends[~captured]
        if len(censored):
            ax.plot(censored, np.interp(censored, t, 1.0 - survival), "|", color=line.get_color(), markersize=9)
        if len(ends) <= FEW_TRIALS:
            ax.plot(t[1:], 1.0 - survival[1:], "o", color=line.get_color(), markersize=4)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("captured by then (Kaplan-Meier)")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(left=0)
    ax.set_title(literal(title) + ": timed-out trials censored (|)", fontsize=10)
    _legend_beside(ax)
    fig.tight_layout()
    return fig


def plot_belief_errors(errors: dict[str, list[list[float]]], every_s: float, path: str | Path, title: str) -> Path:
    """:func:`belief_errors_figure` as a PNG at ``path``."""
    return _save(belief_errors_figure(errors, every_s, title), path)


def belief_errors_figure(errors: dict[str, list[list[float]]], every_s: float, title: str) -> NotebookFigure:
    """The belief's error (the distance from its mean to the true target) over simulated time, per
    group: the median and the interquartile band over the trials still searching at each time,
    drawn while at least :data:`STILL_SEARCHING` of them (and a tenth of the group) are. ``errors``
    maps each group to its trials' samples, one every ``every_s`` seconds from 0."""
    fig = NotebookFigure(figsize=(8.6, 4.5), dpi=DPI)
    ax = fig.add_subplot()
    for label, trials in errors.items():
        trials = [t for t in trials if len(t)]
        if not trials:
            continue
        longest = max(len(t) for t in trials)
        table = np.full((len(trials), longest), np.nan)
        for row, samples in enumerate(trials):
            table[row, : len(samples)] = samples
        running = np.sum(~np.isnan(table), axis=0)
        keep = running >= max(STILL_SEARCHING, math.ceil(0.1 * len(trials)))
        if not keep.any():
            continue
        shown = table[:, keep]
        t = np.arange(longest)[keep] * every_s
        low, median, high = np.nanpercentile(shown, [25, 50, 75], axis=0)
        (line,) = ax.plot(t, median, label=f"{literal(label)} ({len(trials)})")
        ax.fill_between(t, low, high, color=line.get_color(), alpha=0.15, linewidth=0)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("belief mean to true target (m)")
    ax.set_ylim(bottom=0)
    ax.set_xlim(left=0)
    ax.set_title(literal(title) + ": median and quartiles of the trials still searching", fontsize=10)
    _legend_beside(ax, title="arm (trials)")
    fig.tight_layout()
    return fig


def _legend_beside(ax: Axes, title: str | None = None) -> None:
    """The legend right of the axes, where it hides none of the curves (none without labels)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False, title=title)


def _save(fig: Figure, path: str | Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out
