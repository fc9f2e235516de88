"""``harps replay SESSION.mcap``: a logged session played back in the console's layout, read-only.

Keys: space play/pause; ``+``/``-`` speed; left/right seek 5 s (shift: 30 s), home/end; ``n``/``p``
next/previous moment (question, answer, statement, sketch, detection, capture); ``t`` shows the
truth (the target's true path) or the robot's belief (the heatmap of its last decision); ``1``-``7``
and ``0`` the cameras; click the timeline to seek; ``q`` quits. A cut (recovered) file plays up to
the cut with a notice saying so. As in the console, ``clock="manual"`` makes it deterministic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.events import Click, Resize
from textual.timer import Timer

from harps.console.screens import LegendScreen
from harps.console.widgets import CanvasView, LiteralApp, Panel, TooSmall, apply_size_classes, set_titles
from harps.core.domain.scenario import Scenario
from harps.core.printable import visible
from harps.render.camera import camera_view, drone_view, render_view, target_in_view
from harps.render.canvas import Terrain
from harps.render.map import MapPainter, MapState, grid_cells
from harps.replay.playback import Recording

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
TICK_S = 0.1
MARK_WEIGHT = ("detection", "question", "answer", "statement", "sketch", "end", "capture")
"""Moment kinds from least to most telling: one timeline cell shows the last of those it holds."""
MARKS = {"question": "?", "answer": "a", "statement": "s", "sketch": "k", "detection": "d", "capture": "C", "end": "|"}


class Timeline(Panel):
    """The session as one line: moments marked, the playhead as a block; a click seeks."""

    def __init__(self, recording: Recording, *, id: str | None = None) -> None:
        super().__init__(id=id, wrap=False)
        self.recording = recording
        self.t = 0.0

    def draw(self, t: float) -> None:
        self.t = t
        width = max(self.content_region.width, 10)
        duration = max(self.recording.duration, 1e-9)
        cells = ["─"] * width
        rank = [-1] * width
        for m in self.recording.moments:  # a cell shared by several moments shows the weightiest
            i = min(width - 1, int(m.t / duration * (width - 1)))
            weight = MARK_WEIGHT.index(m.kind)
            if weight > rank[i]:
                cells[i], rank[i] = MARKS[m.kind], weight
        head = min(width - 1, int(t / duration * (width - 1)))
        text = Text()
        for i, ch in enumerate(cells):
            text.append(ch, style="reverse bold" if i == head else ("bold yellow" if ch not in "─" else "dim"))
        self.show(text)

    def on_click(self, event: Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None:
            return  # on the border
        width = max(self.content_region.width, 10)
        self.app.seek(min(offset.x, width - 1) / (width - 1) * self.recording.duration)  # type: ignore[attr-defined]


class ReplayApp(LiteralApp):
    """The replay console. Everything it shows of the log is data: drawn literally, controls made visible."""

    TITLE = "HARPS replay"
    CSS_PATH = "../console/harps.tcss"  # the console's stylesheet: one look for both
    BINDINGS = [
        Binding("space", "toggle_play", "play/pause"),
        Binding("plus,equals_sign", "speed(1)", "faster"),
        Binding("minus", "speed(-1)", "slower"),
        Binding("right", "seek_by(5)", "+5 s"),
        Binding("left", "seek_by(-5)", "-5 s"),
        Binding("shift+right", "seek_by(30)", "+30 s", show=False),
        Binding("shift+left", "seek_by(-30)", "-30 s", show=False),
        Binding("home", "seek_to(0)", "start", show=False),
        Binding("end", "seek_to(-1)", "end", show=False),
        Binding("n", "jump(1)", "next moment"),
        Binding("p", "jump(-1)", "previous moment"),
        Binding("t", "toggle_truth", "truth/belief"),
        Binding("l", "legend", "legend"),
        *[Binding(str(i), f"camera({i})", show=False) for i in range(10)],
        Binding("q,ctrl+q", "quit", "quit"),
    ]

    def __init__(self, recording: Recording, *, clock: Literal["wall", "manual"] = "wall", speed: float = 1.0) -> None:
        super().__init__()
        self.recording = recording
        self.clock = clock
        self.t = 0.0
        self.playing = clock == "wall"
        self.speed = speed
        self.show_truth = False
        self.camera = 1 if recording.scenario.cameras else 0
        self.terrain = Terrain(recording.scenario)
        self.painter = MapPainter(recording.scenario, self.terrain)
        self._timer: Timer | None = None
        self._moment: int | None = None
        """Index of the moment last jumped to (so moments in one second are each reached)."""

    def compose(self) -> ComposeResult:
        yield Panel(id="status", wrap=False)
        yield Panel(id="notice")
        with Horizontal(id="main"):
            yield CanvasView(id="map")
            with Vertical(id="side"):
                yield Panel(id="telemetry", wrap=False)
                yield CanvasView(id="camera")
                yield Panel(id="history", wrap=False)
        yield Timeline(self.recording, id="timeline")
        yield TooSmall(id="too-small")

    def on_mount(self) -> None:
        self.screen_stack[0].add_class("-replay")
        for widget_id, title in (
            ("#map", "map (N up)"),
            ("#telemetry", "what the robot knew"),
            ("#history", "questions, answers, statements (accuracy)"),
            ("#timeline", "timeline"),
        ):
            set_titles(self.query_one(widget_id), title)
        notes = []
        if self.recording.cut:
            notes.append(
                f"CUT FILE (recovered): it ends at {self.recording.duration:.0f} s without its end record: "
                f"{self.recording.cut_reason}"
            )
        if self.recording.scenario_problem:
            notes.append(f"MAP: the embedded valley is shown, because {self.recording.scenario_problem}")
        notice = self.query_one("#notice", Panel)
        notice.show(Text("\n".join(visible(note) for note in notes), style="bold"))
        notice.display = bool(notes)
        if self.clock == "wall":
            self._timer = self.set_interval(TICK_S, self._tick)
        self.redraw()

    def on_resize(self, event: Resize) -> None:
        apply_size_classes(self.screen_stack[0], event.size, "The replay keeps its place; q quits.")
        self.call_after_refresh(self.redraw)

    # -- time ----------------------------------------------------------------------------------

    def _tick(self) -> None:
        if self.playing:
            self.advance(TICK_S * self.speed)

    def advance(self, seconds: float) -> None:
        """Move the playhead on (stops at the end)."""
        self.seek(self.t + seconds)
        if self.t >= self.recording.duration:
            self.playing = False

    def seek(self, t: float) -> None:
        self.t = min(max(float(t), 0.0), self.recording.duration)
        self.redraw()

    def action_toggle_play(self) -> None:
        if not self.playing and self.t >= self.recording.duration:
            self.t = 0.0
        self.playing = not self.playing
        self.redraw()

    def action_speed(self, step: int) -> None:
        i = min(range(len(SPEEDS)), key=lambda k: abs(SPEEDS[k] - self.speed))
        self.speed = SPEEDS[min(max(i + step, 0), len(SPEEDS) - 1)]
        self.redraw()

    def action_seek_by(self, seconds: float) -> None:
        self.seek(self.t + seconds)

    def action_seek_to(self, t: float) -> None:
        self.seek(self.recording.duration if t < 0 else t)

    def action_jump(self, direction: int) -> None:
        r = self.recording
        index = r.next_moment(self.t, self._moment) if direction > 0 else r.previous_moment(self.t, self._moment)
        if index is None:
            self.notify("no more moments that way", markup=False)
            return
        moment = r.moments[index]
        self.seek(moment.t)
        self._moment = index
        self.notify(f"{moment.t:.0f} s: {moment.text}", markup=False, timeout=4)

    def action_toggle_truth(self) -> None:
        self.show_truth = not self.show_truth
        self.redraw()

    def action_legend(self) -> None:
        if not isinstance(self.screen, LegendScreen):
            self.push_screen(LegendScreen(self.recording.scenario))

    def action_camera(self, index: int) -> None:
        if index > len(self.recording.scenario.cameras):
            self.notify(f"there is no camera {index}", severity="warning", markup=False)
            return
        self.camera = index
        self.redraw()

    # -- drawing -------------------------------------------------------------------------------

    def redraw(self) -> None:
        r, t = self.recording, self.t
        state = "PLAYING" if self.playing else "PAUSED"
        view = "truth" if self.show_truth else "belief"
        status = Text()
        status.append(" HARPS replay ", style="bold reverse")
        # What changes and matters comes first: a narrow terminal cuts the file name, not the clock.
        status.append(f" t {t:5.0f} / {r.duration:.0f} s  ", style="bold")
        status.append(f"{state} {self.speed:g}x", style="bold green" if self.playing else "bold yellow")
        status.append(f"  {view}  ")
        status.append(visible(f"{r.path.name}  mode {r.info.get('mode')}  seed {r.info.get('seed')}"), style="dim")
        self.query_one("#status", Panel).show(status)
        self._draw_map()
        self._draw_camera()
        self.query_one("#telemetry", Panel).show(self._telemetry())
        self.query_one("#history", Panel).show(self._history())
        self.query_one(Timeline).draw(t)

    def _draw_map(self) -> None:
        r, t = self.recording, self.t
        view = self.query_one("#map", CanvasView)
        size = view.canvas_size
        if size.width <= 0 or size.height <= 0:
            return
        proj = self.painter.projection(size.width, size.height)
        pose = self._drone_pose()
        decision = r.decision(t)
        destination = None if decision is None else r.node(decision.destination)
        heat = None
        truth = r.truth(t)
        if not self.show_truth:
            grid = r.grid(t)
            heat = None if grid is None else grid_cells(proj, *grid)
        state = MapState(
            drone=pose,
            trail=r.trail(t),
            destination=destination,
            sketches=r.sketches(t),
            heat=heat,
            target_path=r.target_path(t) if self.show_truth else [],
            target=(float(truth.target_x), float(truth.target_y)) if self.show_truth and truth is not None else None,
            camera=self.camera,
        )
        view.show(self.painter.frame(size.width, size.height, state))
        set_titles(
            view,
            subtitle=proj.scale_bar() + ("  ◆ target (truth)" if self.show_truth else "  belief at the last decision"),
        )

    def _draw_camera(self) -> None:
        r, t = self.recording, self.t
        view = self.query_one("#camera", CanvasView)
        truth = r.truth(t)
        target = None if truth is None else (float(truth.target_x), float(truth.target_y))
        if self.camera == 0:
            pose, name = drone_view(*self._drone_pose(), r.scenario.sensor), "Drone camera"
        else:
            cam = r.scenario.cameras[self.camera - 1]
            pose, name = camera_view(cam), cam.name
        size = view.canvas_size
        view.show(render_view(self.terrain, pose, size.width, size.height, target))
        seen = target_in_view(pose, target)
        set_titles(view, f"cam {self.camera}: {name}", "" if seen is None else f"TARGET in view, {seen:.0f} m")

    def _drone_pose(self) -> tuple[float, float, float]:
        """x, y, heading of the drone at the playhead (its start before the first flight)."""
        r = self.recording
        d = r.drone(self.t)
        if d is not None:
            return float(d.x), float(d.y), float(d.heading_deg)
        x, y = r.node(r.start_node) or (0.0, 0.0)
        return x, y, 0.0

    def _telemetry(self) -> Text:
        r, t = self.recording, self.t
        text = Text()
        d = r.drone(t)
        if d is not None:
            text.append(f"drone {d.x:.0f}, {d.y:.0f} m  hdg {d.heading_deg:03.0f}°  {d.speed:.1f} m/s\n")
            text.append(
                f"flight left {d.flight_time_left_s:.0f} s  sensor {['-', 'DETECTED', 'CAPTURED'][int(d.reading)]}\n"
            )
        decision = r.decision(t)
        if decision is not None:
            text.append(
                f"decision {decision['index']}: fly to {decision.destination} ({decision.source})\n", style="bold"
            )
            for i, line in enumerate(list(decision.top_actions)[:2], start=1):
                text.append(f" {i}. {line}\n")
        b = r.belief(t)
        if b is not None:
            text.append(f"belief: spread {b.spread_m:.0f} m  ESS {b.ess:.0f}  P(road) {b.p_road:.2f}\n")
        question = r.pending_question(t)
        if question:
            text.append(f"waiting for an answer: {visible(question)}", style="cyan")
        return text

    def _history(self) -> Text:
        lines = self.recording.history_until(self.t)
        height = max(self.query_one("#history").content_region.height, 1)
        text = Text()
        for h in lines[-height:]:
            text.append(f"{h.t:4.0f} ", style="dim")
            style = {"question": "cyan", "answer": "", "statement": "green"}[h.kind]
            text.append(visible(h.text), style=style)
            if h.accuracy is not None:
                text.append(f"  ({h.accuracy:.0%})", style="bold green" if h.accuracy >= 0.5 else "bold red")
            text.append("\n")
        text.rstrip()
        return text

    def action_quit(self) -> None:  # type: ignore[override]
        if self._timer is not None:
            self._timer.stop()
        self.exit()


def create_replay(
    path: str | Path, *, clock: Literal["wall", "manual"] = "wall", speed: float = 1.0, scenario: Scenario | None = None
) -> ReplayApp:
    """The replay console for ``path``; :class:`SessionLogError` if it is not a session log."""
    return ReplayApp(Recording(path, scenario=scenario), clock=clock, speed=speed)
