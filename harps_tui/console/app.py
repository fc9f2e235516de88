"""The operator console: one Textual app over a :class:`~harps.console.controller.ConsoleSession`.

:func:`create_app` is the single factory the command line, ``harps script`` and the snapshot
tests share. With ``clock="wall"`` a 10 Hz timer paces simulated time (``speed`` simulated
seconds per second) and each batch of seconds is stepped in a worker thread, so planning never
blocks the interface; with ``clock="manual"`` nothing moves until :meth:`HarpsApp.step_seconds`
is called, which makes tests and scripted trials deterministic.

Screen refresh is budgeted for SSH: the map redraws only rows that changed, and the belief
heatmap is recomputed at most every ``heat_interval_s`` wall seconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from rich.text import Text
from textual.app import ComposeResult, SystemCommand
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.events import Resize
from textual.geometry import Size
from textual.message import Message
from textual.screen import Screen
from textual.timer import Timer

from harps.console.commands import ClockCommand, ViewCommand
from harps.console.controller import ConsoleSession, ConsoleView, Reply
from harps.console.panels import InputMode, feed_text, key_hints_text, question_text, status_text, telemetry_text
from harps.console.screens import ConfirmQuitScreen, HelpScreen, LegendScreen, ResultScreen, SurveyScreen
from harps.console.widgets import (
    CanvasView,
    CommandLine,
    LiteralApp,
    MapView,
    Panel,
    TooSmall,
    apply_size_classes,
    set_titles,
)
from harps.core.domain.scenario import Scenario
from harps.core.mission.survey import SurveyItem, scores
from harps.core.mission.trial import TrialSpec
from harps.render.camera import camera_view, drone_view, render_view, target_in_view
from harps.render.canvas import Terrain
from harps.render.map import MapPainter, MapState, heat_cells

TICK_S = 0.1
"""Wall seconds between clock ticks."""
MAX_BATCH = 8
"""Most simulated seconds one worker batch steps (a fast clock catches up in batches)."""
HEAT_INTERVAL_S = 2.0
"""Default wall seconds between heatmap recomputations: a full repaint is large, so it stays rare over
SSH (decision record 015)."""


@dataclass
class Stepped(Message):
    """Worker to screen: a batch of simulated seconds is done."""

    left: int
    """Seconds of the batch not stepped (lines were waiting, or the clock stopped): the clock keeps them."""


@dataclass
class LineDone(Message):
    """Worker to screen: a line queued behind a step was carried out."""

    text: str
    """The line as typed."""
    reply: Reply
    """What the console answered."""


@dataclass
class Drained(Message):
    """Worker to screen: every queued line is done."""


@dataclass
class Closed(Message):
    """Worker to screen: the lines typed before quitting are done, and the session and its log are closed."""


class HarpsApp(LiteralApp):
    """The live console."""

    TITLE = "HARPS"
    CSS_PATH = "harps.tcss"
    BINDINGS = [
        Binding("ctrl+q,ctrl+c", "ask_to_quit", "quit", priority=True),
        Binding("f1", "help", "help"),
        Binding("question_mark", "help", "help", show=False),
        Binding("pageup", "scroll_feed(1)", "older events", show=False),
        Binding("pagedown", "scroll_feed(-1)", "newer events", show=False),
    ]

    def __init__(
        self,
        live: ConsoleSession,
        *,
        clock: Literal["wall", "manual"] = "wall",
        heat_interval_s: float = HEAT_INTERVAL_S,
        show_wall_times: bool = True,
    ) -> None:
        super().__init__()
        self.live = live
        self.clock = clock
        self.show_wall_times = show_wall_times
        """Show the planner's wall-clock time (off for snapshot tests: it is the one figure that varies)."""
        self.heat_interval_s = heat_interval_s
        self.terrain = Terrain(live.scenario)
        self.painter = MapPainter(live.scenario, self.terrain)
        self._budget = 0.0
        self._stepping = False
        self._heat: np.ndarray | None = None
        self._heat_at = -1e9
        self._heat_shape: tuple[int, int] | None = None
        self._ended_shown = False
        self._feed_back = 0
        """Feed lines scrolled back from the newest (PgUp, PgDn)."""
        self._feed_title = "events"
        self._feed_seen = 0
        self._announced: tuple[int, str, float] | None = None
        """The question last announced with the bell (a new one rings it again)."""
        self._queued: deque[str] = deque()
        self._draining = False
        self._quitting = False
        self._timer: Timer | None = None
        self.map_build_ms: list[float] = []
        """Wall milliseconds of each map frame built (for the benchmark)."""

    # -- layout --------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        yield Panel(id="status", wrap=False)
        with Horizontal(id="main"):
            yield MapView(id="map")
            with Vertical(id="side"):
                yield Panel(id="telemetry", wrap=False)
                yield CanvasView(id="camera")
                yield Panel(id="question")
        yield Panel(id="feed", wrap=False)
        yield Panel(id="reply")
        yield CommandLine(lambda: self.live.labels, id="command")
        yield Panel(id="keys", wrap=False)
        yield TooSmall(id="too-small")

    def on_mount(self) -> None:
        for widget_id, title in (
            ("#map", "map (N up)"),
            ("#telemetry", "telemetry"),
            ("#question", "question"),
            ("#feed", "events"),
        ):
            set_titles(self.query_one(widget_id), title)
        self._apply_layout()
        self.query_one(CommandLine).focus()
        if self.clock == "wall":
            self._timer = self.set_interval(TICK_S, self._tick)
            loop = asyncio.get_running_loop()
            for sig in (signal.SIGHUP, signal.SIGTERM):
                # not the main thread, or no signals here
                with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                    loop.add_signal_handler(sig, self._hang_up)
        self.refresh_views()

    def on_resize(self, event: Resize) -> None:
        self._apply_layout(event.size)

    @property
    def main_screen(self) -> Screen[None]:
        """The console's own screen (help, result and survey screens stack above it)."""
        return self.screen_stack[0]

    def _apply_layout(self, size: Size | None = None) -> None:
        size = size or self.size  # during a resize event, self.size is still the old size
        state = "The mission is over." if self.live.finished else "The mission keeps running; Ctrl+Q ends it."
        apply_size_classes(self.main_screen, size, state)
        self.call_after_refresh(self._keep_focus)

    def _keep_focus(self) -> None:
        """After a resize (the layout hidden below 80x24 and shown again), the keyboard goes back to
        the command line if nothing on the console's screen has it."""
        if self.screen is self.main_screen and not self.main_screen.has_class("-too-small"):
            focused = self.focused
            if focused is None or not focused.display or not focused.is_attached:
                self.query_one(CommandLine).focus()

    def get_system_commands(self, screen: Screen[Any]) -> Iterable[SystemCommand]:
        yield from super().get_system_commands(screen)
        yield SystemCommand("Pause or resume", "Stop or restart the simulation clock", self.action_toggle_pause)
        yield SystemCommand(
            "Toggle heatmap", "Show or hide the robot's belief on the map", lambda: self.run_line("heatmap")
        )
        yield SystemCommand("Help", "Commands and keys", self.action_help)
        yield SystemCommand("Drone camera", "Show the drone's own camera", lambda: self.run_line("cam 0"))
        yield SystemCommand("Quit session", "End the trial and finish the log (asks first)", self.action_ask_to_quit)

    # -- the clock -----------------------------------------------------------------------------

    def _tick(self) -> None:
        live = self.live
        if live.finished:
            self._show_end()
            return
        if live.paused or self._stepping or self.screen is not self.main_screen:
            return  # an overlay (help, legend, a dialog) holds the clock: nothing runs out unseen
        self._budget += TICK_S * live.speed
        n = int(self._budget)
        if n >= 1:
            self._budget -= n
            self._stepping = True
            self.run_worker(lambda: self._advance(min(n, MAX_BATCH)), thread=True, group="clock", exit_on_error=True)

    def _advance(self, n: int) -> None:
        """Worker thread: step ``n`` simulated seconds, then tell the screen.

        The batch stops early when the clock is paused or lines are waiting: the lock is not fair,
        so a typed answer could otherwise wait behind several seconds and miss its question.
        """
        done = 0
        try:
            while done < n and not (self.live.finished or self.live.paused or self._queued):
                self.live.advance()
                done += 1
        finally:
            self.post_message(Stepped(n - done))  # thread-safe; dropped if the app has closed meanwhile

    def on_stepped(self, message: Stepped) -> None:
        self._stepping = False
        self._budget += message.left
        self.refresh_views()

    def step_seconds(self, seconds: int = 1) -> None:
        """Manual clock: step ``seconds`` simulated seconds now and redraw (tests, scripts)."""
        for _ in range(seconds):
            self.live.advance()
        self.refresh_views()

    def _hang_up(self) -> None:
        """SIGHUP / SIGTERM (an SSH drop): finish the log and leave."""
        self.action_quit_session()

    def _stop_timer(self) -> None:
        if self._timer is not None:
            self._timer.stop()
            self._timer = None

    # -- drawing -------------------------------------------------------------------------------

    def input_mode(self, view: ConsoleView | None = None) -> InputMode:
        """Where a key goes now: the command line, the map's shortcuts, or the map answering a question."""
        if not self.query_one(MapView).has_focus:
            return "COMMAND"
        view = view or self.live.view
        return "ANSWER" if view.pending is not None and not view.finished else "MAP"

    def show_mode(self, view: ConsoleView | None = None) -> None:
        """The mode and its keys, in the status bar and the key-hint footer."""
        view = view or self.live.view
        mode = self.input_mode(view)
        self.query_one(MapView).answering = view.pending is not None and not view.finished
        self.query_one("#status", Panel).show(status_text(self.live, view, mode))
        self.query_one("#keys", Panel).show(
            key_hints_text(mode, drawing=bool(view.draft), asking=view.pending is not None)
        )

    def on_descendant_focus(self) -> None:
        self.show_mode()

    def on_descendant_blur(self) -> None:
        self.show_mode()

    def refresh_views(self) -> None:
        """Redraw everything that may have changed, from one snapshot of the session."""
        live = self.live
        view = live.view
        self.show_mode(view)
        compact = self.main_screen.has_class("-compact")
        telemetry = telemetry_text(view, live.scenario, compact=compact, wall_times=self.show_wall_times)
        self.query_one("#telemetry", Panel).show(telemetry)
        question = self.query_one("#question", Panel)
        question.show(question_text(live, view))
        question.set_class(view.pending is not None, "-asking")
        if view.pending is not None and view.pending != self._announced:
            self.bell()  # a new question: the operator may be looking at the map or a camera
        self._announced = view.pending
        feed = self.query_one("#feed", Panel)
        height = feed.size.height or 3  # the content size, inside the border
        if self._feed_back:  # scrolled back: lines added since move the newest away, not the view
            self._feed_back += view.feed_count - self._feed_seen
        self._feed_seen = view.feed_count
        self._feed_back = min(self._feed_back, max(0, len(view.feed) - height))
        feed.show(feed_text(view, height, self._feed_back))
        back = self._feed_back
        title = "events" if not back else f"events: {back} line{'' if back == 1 else 's'} back (PgDn for newer)"
        if title != self._feed_title:
            set_titles(feed, title)
            self._feed_title = title
        self.draw_camera(view)
        self.draw_map(view)
        if view.finished:
            self._show_end()

    def draw_map(self, snapshot: ConsoleView | None = None) -> None:
        s = snapshot or self.live.view
        view = self.query_one(MapView)
        size = view.canvas_size
        if size.width <= 0 or size.height <= 0:
            return
        t0 = time.perf_counter()
        live = self.live
        proj = self.painter.projection(size.width, size.height)
        heat = None
        if s.heatmap:
            now = time.monotonic()
            due = self.clock == "manual" or now - self._heat_at >= self.heat_interval_s
            if due or self._heat_shape != (size.height, size.width):
                self._heat = heat_cells(proj, s.xy, s.weights)
                self._heat_at, self._heat_shape = now, (size.height, size.width)
            heat = self._heat
        d = s.drone
        destination = None
        if s.decision is not None and s.action_end is not None:
            x, y = live.scenario.roads.nodes[s.decision.destination]
            destination = (x, y)
        state = MapState(
            drone=(d.x, d.y, d.heading_deg),
            trail=list(s.trail),
            destination=destination,
            sketches=list(s.sketches),
            draft=list(s.draft),
            heat=heat,
            cursor=view.cursor if view.has_focus or view.pointed else None,
            target_path=list(s.target_path),  # empty until the trial is over
            camera=s.camera,
        )
        canvas = self.painter.frame(size.width, size.height, state)
        view.show(canvas)
        self.map_build_ms.append((time.perf_counter() - t0) * 1000.0)
        subtitle = proj.scale_bar()
        if view.has_focus or view.pointed:
            x, y = proj.point(*view.cursor)
            subtitle += f"  cursor {x:.0f}, {y:.0f}"
        elif size.width >= 60:
            area = live.scenario.area
            subtitle += f"  x 0-{area.width:.0f} m east, y 0-{area.height:.0f} m north"
        set_titles(view, subtitle=subtitle)

    def draw_camera(self, snapshot: ConsoleView | None = None) -> None:
        s = snapshot or self.live.view
        live = self.live
        view = self.query_one("#camera", CanvasView)
        d = s.drone
        pose = (
            drone_view(d.x, d.y, d.heading_deg, live.scenario.sensor)
            if s.camera == 0
            else camera_view(live.scenario.cameras[s.camera - 1])
        )
        target = None if s.truth is None else (s.truth.target_x, s.truth.target_y)
        size = view.canvas_size
        view.show(render_view(self.terrain, pose, size.width, size.height, target))
        seen = target_in_view(pose, target)
        set_titles(
            view,
            f"cam {s.camera}: {live.camera_name(s.camera)}",
            "" if seen is None else f"TARGET in view, {seen:.0f} m",
        )

    def on_canvas_view_resized(self, message: CanvasView.Resized) -> None:
        if message.view.id == "camera":
            self.draw_camera()
        else:
            self.draw_map()

    # -- input ---------------------------------------------------------------------------------

    def on_input_submitted(self, event: CommandLine.Submitted) -> None:
        if not isinstance(event.input, CommandLine):
            return
        text = event.value.strip()
        if not text:
            return
        event.input.remember(text)  # a refused line is recalled with Up; the next line starts clean
        self.run_line(text)

    def run_line(self, text: str) -> bool | None:
        """Run one command line as the operator typed it: True accepted, False refused, None
        queued because the worker is in the middle of a step (the reply comes when it ends).

        The console never waits for the planner: while a step holds the session, lines queue in
        order and one worker thread carries them out after it.
        """
        if self._queued or self._draining or not self.live.lock.acquire(blocking=False):
            self._queued.append(text)
            if not self._draining:
                self._draining = True
                self.run_worker(self._drain_lines, thread=True, group="commands", exit_on_error=True)
            return None
        try:
            reply = self.live.execute(text)
        finally:
            self.live.lock.release()
        return self._show_reply(text, reply, queued=False)

    def _drain_lines(self) -> None:
        """Worker thread: carry out queued lines in order; the screen shows each reply as it comes.

        After a quit, the lines typed before it are carried out (and logged) first, then the
        session and its log are closed.
        """
        while self._queued:
            text = self._queued.popleft()
            self.post_message(LineDone(text, self.live.execute(text)))
        if self._quitting:
            self.live.close()
            self.post_message(Closed())
        else:
            self.post_message(Drained())

    def on_line_done(self, message: LineDone) -> None:
        self._show_reply(message.text, message.reply, queued=True)

    def on_drained(self, message: Drained) -> None:
        self._draining = False
        if self._queued or self._quitting:  # lines typed, or a quit, after the worker found the queue empty
            self._draining = True
            self.run_worker(self._drain_lines, thread=True, group="commands", exit_on_error=True)

    def _show_reply(self, text: str, reply: Reply, queued: bool) -> bool:
        line = self.query_one("#reply", Panel)
        line.show(Text(reply.message))
        line.set_class(not reply.ok, "-error")
        if not reply.ok:
            if reply.bug:
                self.notify(reply.message, title="internal error", severity="error", markup=False, timeout=15)
            else:
                self.notify(reply.message, title=text, severity="warning", markup=False, timeout=4)
        command = reply.command
        if isinstance(command, ViewCommand) and command.action == "help":
            self.action_help()
        elif isinstance(command, ViewCommand) and command.action == "legend":
            if not isinstance(self.screen, LegendScreen):
                self.push_screen(LegendScreen(self.live.scenario))
        elif isinstance(command, ViewCommand) and command.action == "quit":
            self.action_ask_to_quit()  # as the quit keys: during a mission, ask first
            return True
        elif isinstance(command, ClockCommand):
            self._budget = 0.0
        self.refresh_views()
        return reply.ok

    def on_map_view_run_line(self, message: MapView.RunLine) -> None:
        self.run_line(message.text)

    def on_map_view_add_vertex(self, message: MapView.AddVertex) -> None:
        view = self.query_one(MapView)
        size = view.canvas_size
        x, y = self.painter.projection(size.width, size.height).point(*view.cursor)
        self.run_line(f"v {x:.0f} {y:.0f}")

    def on_map_view_clicked(self, message: MapView.Clicked) -> None:
        if self.live.draft:  # drawing: a click is the next vertex (space or v adds the first)
            self.on_map_view_add_vertex(MapView.AddVertex())

    def on_map_view_to_command_line(self, message: MapView.ToCommandLine) -> None:
        self.query_one(CommandLine).focus()

    def on_map_view_toggle_pause(self, message: MapView.TogglePause) -> None:
        self.action_toggle_pause()

    def on_map_view_finish(self, message: MapView.Finish) -> None:
        command = self.query_one(CommandLine)
        if self.live.draft:
            command.value = "done "
            command.cursor_position = len(command.value)
            line = self.query_one("#reply", Panel)
            line.show(Text("name the sketch: done LABEL [slow|fast|impassable|speed=F], Enter"))
            line.set_class(False, "-error")
        command.focus()

    def on_map_view_type_in_command_line(self, message: MapView.TypeInCommandLine) -> None:
        command = self.query_one(CommandLine)
        command.focus()
        command.insert_text_at_cursor(message.character)

    def on_command_line_leave(self, message: CommandLine.Leave) -> None:
        self.query_one(MapView).focus()

    def on_command_line_leave_with(self, message: CommandLine.LeaveWith) -> None:
        view = self.query_one(MapView)
        view.focus()
        view.press_key(message.key)

    def action_scroll_feed(self, pages: int) -> None:
        """PgUp / PgDn: page through the event feed's history (PgDn back to the newest)."""
        height = self.query_one("#feed", Panel).size.height or 3
        self._feed_back = max(0, self._feed_back + pages * max(1, height - 1))
        self.refresh_views()

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def action_toggle_pause(self) -> None:
        self.run_line("toggle")  # decided when carried out: two presses during a step pause and resume

    async def action_quit(self) -> None:
        """Textual's own quit (the command palette's "Quit the application") asks first too."""
        self.action_ask_to_quit()

    def action_ask_to_quit(self) -> None:
        """Ctrl+Q or Ctrl+C: during a mission, ask first (a slip of the hand would end a trial);
        once it is over, leave."""
        if self._quitting or isinstance(self.screen, ConfirmQuitScreen):
            return
        if self.live.finished:
            self.action_quit_session()
            return
        self.push_screen(ConfirmQuitScreen(), lambda end: self.action_quit_session() if end else None)

    def action_quit_session(self) -> None:
        """End the trial and leave, once the lines typed before are done (a worker closes the log)."""
        self._stop_timer()
        if self._quitting:
            return
        self._quitting = True
        if not self._draining:
            self._draining = True
            self.run_worker(self._drain_lines, thread=True, group="commands", exit_on_error=True)

    def on_closed(self, message: Closed) -> None:
        self.exit()

    # -- the end -------------------------------------------------------------------------------

    def _show_end(self) -> None:
        if self._ended_shown or self.live.ended is None:
            return
        self._ended_shown = True
        self._stop_timer()
        self._show_summary()

    def _show_summary(self) -> None:
        """The summary over the map (which shows the truth now): on to the questionnaire, or quit."""
        live = self.live
        assert live.ended is not None
        screen = ResultScreen(live.ended, live.view.figures, str(live.log_path), live.survey_done)
        self.push_screen(screen, self._after_summary)

    def _after_summary(self, choice: str | None) -> None:
        if choice == "survey":
            self.push_screen(SurveyScreen(), self._surveyed)
        elif choice == "quit":
            self.action_quit_session()

    def _surveyed(self, answers: list[tuple[SurveyItem, float | None]] | None) -> None:
        if answers:
            self.live.answer_survey(answers)
            s = scores(answers)
            self.notify(
                f"Thank you. Workload (RTLX) {s['rtlx']:.1f}; trust (MDMT) {s['mdmt_trust']:.1f}.",
                timeout=30,
                markup=False,
            )
        self.refresh_views()
        self._show_summary()  # the summary stays until q


def create_app(
    scenario: Scenario,
    spec: TrialSpec,
    log_path: str | Path,
    *,
    clock: Literal["wall", "manual"] = "wall",
    speed: float = 1.0,
    start_ns: int | None = None,
    heat_interval_s: float = HEAT_INTERVAL_S,
    show_wall_times: bool = True,
    sims_cap: int | None = None,
) -> HarpsApp:
    """The console for a new session of ``spec`` logged to ``log_path``.

    On the wall clock the robot plans ahead for as long as each action takes (the session's
    simulation budget is the floor, ``sims_cap`` the cap); on the manual clock (tests) it plans
    with the simulation budget alone, so the run is deterministic.
    """
    live = ConsoleSession(
        scenario, spec, log_path, start_ns=start_ns, speed=speed, anytime=clock == "wall", sims_cap=sims_cap
    )
    return HarpsApp(live, clock=clock, heat_interval_s=heat_interval_s, show_wall_times=show_wall_times)
