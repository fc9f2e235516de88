"""The console's text panels as Rich ``Text``, built from one :class:`~harps.console.controller.ConsoleView` snapshot.

Kept apart from the widgets so what the operator reads can be tested without a terminal.
Everything that comes from the operator or the scenario is appended as plain text (no markup).
"""

from __future__ import annotations

from typing import Literal

from rich.text import Text

from harps.console.controller import ConsoleSession, ConsoleView
from harps.console.places import node_place
from harps.core.domain.scenario import Scenario

FEED_STYLES = {
    "robot": "bold cyan",
    "operator": "green",
    "answer": "cyan",
    "sketch": "yellow",
    "error": "red",
    "info": "dim",
    "end": "bold magenta",
}


InputMode = Literal["COMMAND", "MAP", "ANSWER"]
"""Where a key goes: the command line; the map's single-key shortcuts; the map with the answer
keys bound, while a question waits."""

KEY_HINTS: dict[str, tuple[tuple[str, str], ...]] = {
    "COMMAND": (("Enter", "run"), ("Up/Down", "history"), ("Tab", "complete"), ("Esc", "map keys"), ("F1", "help")),
    "MAP": (
        ("arrows", "cursor"),
        ("space", "vertex"),
        ("Enter", "finish"),
        ("0-9", "camera"),
        ("p", "pause"),
        ("h", "heatmap"),
        ("Esc", "command line"),
    ),
    "ANSWER": (("y", "yes"), ("n", "no"), ("d", "don't know"), ("0-9", "camera"), ("Esc", "command line")),
}
"""The keys each mode offers, as the footer lists them."""


def key_hints_text(mode: InputMode, *, drawing: bool = False, asking: bool = False) -> Text:
    """The footer: the mode, then its keys (as lazygit, k9s and htop show theirs)."""
    text = Text()
    text.append(f" {mode} ", style="bold reverse")
    hints = list(KEY_HINTS[mode])
    if mode == "COMMAND" and asking:
        hints.insert(0, ("y/n/d Enter", "answer"))
    if mode == "MAP" and drawing:
        hints.insert(0, ("Backspace", "undo vertex"))
    for key, what in [*hints, ("Ctrl+Q", "quit")]:
        text.append(f" {key}", style="bold")
        text.append(f" {what} ")
    return text


def status_text(live: ConsoleSession, view: ConsoleView, input_mode: InputMode = "COMMAND") -> Text:
    """One line: scenario, seed, mode, time, clock, and where keys go."""
    s = live.scenario
    clock = "PAUSED" if view.paused else f"running {view.speed:g}x"
    if view.finished:
        clock = "trial over"
    text = Text()
    text.append(" HARPS ", style="bold reverse")
    text.append(f" {s.name}  seed {live.spec.seed}  mode {live.config.mode}  ")
    text.append(f"t {view.t:5.0f} s  ", style="bold")
    text.append(clock, style="bold yellow" if view.paused else "bold green")
    if view.draft:
        text.append(f"  drawing: {len(view.draft)} vertices", style="dark_orange")
    if view.planner_compiling:
        text.append("  planner compiling (first start): flying to the likeliest place", style="bold magenta")
    text.append(f"  keys: {input_mode}", style="bold cyan")
    if view.pending is not None and not view.finished:
        text.append("  QUESTION WAITING", style="bold yellow")
    return text


def _duration(seconds: float) -> str:
    """A planning time: milliseconds below a second, else seconds."""
    return f"{seconds * 1000:.0f} ms" if seconds < 1.0 else f"{seconds:.1f} s"


def telemetry_text(
    view: ConsoleView,
    scenario: Scenario,
    *,
    compact: bool = False,
    wall_times: bool = True,
    top: int = 3,
) -> Text:
    """Time, flight, action (its destination named so the operator can find it on the map),
    planner figures (with the ``top`` actions) and the belief."""
    d = view.drone
    decision = view.decision
    end = view.action_end
    eta = "" if end is None else f" ETA {max(0.0, end - view.t):.0f} s"
    b = view.belief
    place = "" if decision is None else node_place(scenario, decision.destination)
    text = Text()
    if compact:
        text.append(f"t {view.t:.0f} s  flight left {d.flight_time_left_s:.0f} s\n")
        text.append(f"drone {d.x:.0f},{d.y:.0f} {d.heading_deg:03.0f}° {d.speed:.1f} m/s\n")
        if decision is not None:
            text.append(f"fly to {decision.destination}{eta}: {place}\n", style="bold")
        if b is not None:
            text.append(f"ESS {b.ess:.0f}  P(road) {b.p_road:.2f}  ±{b.spread_m:.0f} m")
        return text
    text.append(f"t {view.t:.0f} s   flight left {d.flight_time_left_s:.0f} s\n")
    text.append(f"drone {d.x:.0f}, {d.y:.0f} m  hdg {d.heading_deg:03.0f}°  {d.speed:.1f} m/s\n")
    if decision is not None:
        text.append(f"action: fly to node {decision.destination}{eta}, {place}\n", style="bold")
        timing = f", {_duration(decision.elapsed_s)}" if wall_times else ""
        # A predicted plan is one of the forecast's searches: show what the whole forecast spent too.
        spent = decision.forecast_simulations
        sims = f"{decision.simulations:,}" + (f" of {spent:,}" if spent > decision.simulations else "")
        text.append(
            f"planner: {sims} sims, {decision.source}{timing}, depth {decision.tree_depth}\n",
            style="dim",
        )
        for i, line in enumerate(decision.top_actions[:top], start=1):
            text.append(f" {i}. {line}\n")
    else:
        text.append("action: planning the first move\n", style="dim")
    if b is not None:
        text.append(f"belief: spread {b.spread_m:.0f} m  ESS {b.ess:.0f}  P(road) {b.p_road:.2f}")
    return text


def question_text(live: ConsoleSession, view: ConsoleView) -> Text:
    """The robot's question with its keys and countdown, or why there is none."""
    if not live.asks:
        return Text(f"No questions in {live.config.mode} mode.", style="dim")
    if view.pending is None:
        return Text("No question pending.", style="dim")
    question = view.pending[1]
    left = None if view.question_expires is None else max(0.0, view.question_expires - view.t)
    if left is not None and live.wall_answer_window:
        left /= view.speed  # the person's seconds, as the window is counted
    text = Text()
    text.append("ROBOT ASKS: ", style="bold cyan")
    text.append(question + "\n", style="bold")
    text.append("[y]es [n]o [d]on't know", style="cyan")  # short enough for the compact layout's 34 columns
    if left is not None:
        text.append(f"  {left:.0f} s left", style="bold yellow" if left > 3 else "bold red")
    return text


def feed_text(view: ConsoleView, lines: int, back: int = 0) -> Text:
    """``lines`` feed lines, newest last, ending ``back`` lines before the newest (scrolled back)."""
    text = Text()
    end = len(view.feed) - max(0, back)
    for item in view.feed[max(0, end - lines) : end] if lines > 0 else ():
        text.append(f"{item.t:5.0f} ", style="dim")
        text.append(item.text + "\n", style=FEED_STYLES.get(item.kind, ""))
    text.rstrip()
    return text
