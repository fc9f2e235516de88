"""A console session: the trial, its log, and what the operator's screen shows, without any UI.

:class:`ConsoleSession` is shared by the live console (:mod:`harps.app`), ``harps script``
and the tests. It owns the :class:`~harps.core.mission.session.Session` and its :class:`~harps.core.mission.recording.Recorder`
and keeps the operator-side state: the sketch being drawn, the camera shown, the clock (paused,
speed), the event feed, the drone's path and the latest telemetry. Every operator action arrives
as one line of text (:func:`harps.commands.parse_command`); map shortcuts are turned into the
same lines, so every action is logged on ``/harps/command`` with what the console replied.

Thread safety: the console steps the session in a worker thread while the operator types, so
:meth:`advance`, :meth:`execute` and :meth:`answer_survey` take one lock (the MCAP writer is not
thread-safe either). Nothing here paces time: the caller decides when to :meth:`advance`, which
is what makes scripted trials deterministic.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from harps.commands import (
    AnswerCommand,
    CameraCommand,
    CancelCommand,
    ClockCommand,
    Command,
    DoneCommand,
    SketchCommand,
    StatementCommand,
    UndoCommand,
    VertexCommand,
    ViewCommand,
    parse_command,
)
from harps.core.domain.codebook import make_sketch
from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.scenario import Scenario
from harps.core.errors import HarpsError, SessionError
from harps.core.mission.events import (
    AnswerGiven,
    BeliefSummary,
    CameraSwitched,
    CommandEntered,
    Decision,
    DroneState,
    Event,
    QuestionAsked,
    SketchAdded,
    StatementMade,
    SurveyAnswered,
    TrialEnded,
    Truth,
)
from harps.core.mission.recording import Recorder
from harps.core.mission.session import Session, SessionConfig
from harps.core.mission.survey import SurveyItem
from harps.core.mission.trial import TrialSpec, session_metadata

FEED_LINES = 200
"""Event feed lines kept for the screen."""
TRAIL_POINTS = 2000
"""Drone positions kept for its drawn path."""


@dataclass(frozen=True)
class Reply:
    """What the console answers to one line."""

    ok: bool
    message: str
    command: Command | None = None
    """The parsed command (None when it did not parse)."""
    bug: bool = False
    """The line failed because of an error in harps itself, not because of what was typed."""


@dataclass(frozen=True)
class _View:
    """What the screen may read of the session, taken under the lock."""

    t: float
    action_end: float | None
    pending: tuple[int, str, float] | None
    labels: tuple[str, ...]
    sketches: tuple[tuple[str, np.ndarray], ...]
    finished: bool
    ended: TrialEnded | None
    xy: np.ndarray
    weights: np.ndarray


_TRIAL_COMMANDS = (SketchCommand, VertexCommand, DoneCommand, UndoCommand, CancelCommand, StatementCommand,
                   AnswerCommand)
"""Commands that change what the robot is told: refused once the trial is over."""


@dataclass(frozen=True)
class FeedLine:
    """One line of the event feed."""

    t: float
    kind: str
    """robot, operator, answer, sketch, error, info or end (the screen styles by it)."""
    text: str


def default_console_log(log_dir: str | Path, seed: int, start_ns: int) -> Path:
    """``<dir>/session-<UTC start>-seed<N>.mcap`` (DESIGN section 5: start time + seed)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(start_ns / 1e9))
    return Path(log_dir) / f"session-{stamp}-seed{seed}.mcap"


class ConsoleSession:
    """A trial with an operator at the console, logged to ``log_path``."""

    def __init__(self, scenario: Scenario, spec: TrialSpec, log_path: str | Path, *, start_ns: int | None = None) -> None:
        if spec.session.human != "operator":
            spec = replace(spec, session=replace(spec.session, human="operator"))
        self.scenario = scenario
        self.spec = spec
        self.config: SessionConfig = spec.session
        self.session = Session(scenario, spec.session, seed=spec.seed)
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        self.log_path = Path(log_path)
        self.recorder = Recorder(self.log_path, session_metadata(spec, scenario), self.start_ns,
                                 roads=(scenario.node_array, scenario.edge_array), console=True)
        self.lock = threading.RLock()
        self.draft: list[tuple[float, float]] = []
        self.camera = 1 if scenario.cameras else 0
        self.paused = False
        self.speed = 1.0
        self.heatmap = True
        self.feed: deque[FeedLine] = deque(maxlen=FEED_LINES)
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_POINTS)
        x, y = scenario.roads.nodes[scenario.drone.start_node]
        self.drone: DroneState = DroneState(0.0, float(x), float(y), 0.0, 0.0, scenario.drone.start_node, 0,
                                            float(scenario.drone.flight_time_s))
        self.truth: Truth | None = None
        self.belief: BeliefSummary | None = None
        self.decision: Decision | None = None
        self.survey_done = False
        self._view = _View(0.0, None, None, (), (), False, None, np.zeros((0, 2)), np.zeros(0))
        self._write(self.session.start())
        self._publish()

    # -- state for the screen ------------------------------------------------------------------
    # The screen reads a view published under the lock after every step and command, never the
    # session itself: while the worker steps, the session's clock and flight are mid-update.

    @property
    def t(self) -> float:
        """Simulated seconds so far."""
        return self._view.t

    @property
    def action_end(self) -> float | None:
        """Simulated second the action under way ends, or None."""
        return self._view.action_end

    @property
    def pending(self) -> tuple[int, str, float] | None:
        """(question id, text, asked at) of the question waiting for an answer, or None."""
        return self._view.pending

    @property
    def finished(self) -> bool:
        """The trial is over (captured, out of time, or stopped)."""
        return self._view.finished

    @property
    def ended(self) -> TrialEnded | None:
        return self._view.ended

    @property
    def labels(self) -> tuple[str, ...]:
        """Labels of the sketches in the codebook."""
        return self._view.labels

    @property
    def sketches(self) -> tuple[tuple[str, np.ndarray], ...]:
        """(label, reduced polygon) of every sketch in the codebook."""
        return self._view.sketches

    @property
    def asks(self) -> bool:
        """The robot asks questions in this mode."""
        return self.session.asks

    @property
    def camera_name(self) -> str:
        return "Drone camera" if self.camera == 0 else self.scenario.cameras[self.camera - 1].name

    def question(self) -> tuple[str, float | None] | None:
        """(text, simulated seconds left to answer) of the pending question, or None."""
        view = self._view
        if view.pending is None:
            return None
        return view.pending[1], None if view.action_end is None else max(0.0, view.action_end - view.t)

    def particles(self) -> tuple[np.ndarray, np.ndarray]:
        """The belief's target positions (n, 2) and weights as last published, for the heatmap."""
        view = self._view
        return view.xy, view.weights

    def _publish(self) -> None:
        """Take the screen's view of the session (call with the lock held)."""
        s = self.session
        b = s.belief
        self._view = _View(s.time, s.action_end, s.pending_question, s.codebook.labels,
                           tuple((sk.label, sk.vertices) for sk in s.codebook.sketches), s.finished, s.ended,
                           b.states[:, [TARGET_X, TARGET_Y]], b.weights.copy())

    # -- the clock -----------------------------------------------------------------------------

    def advance(self) -> list[Event]:
        """One simulated second (nothing once the trial is over); the events it produced."""
        with self.lock:
            if self.session.finished:
                return []
            events = self.session.step()
            self._write(events)
            self._publish()
            return events

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` simulated seconds, or to the end of the trial."""
        end = self.t + seconds
        while not self.finished and self.t < end - 1e-9:
            self.advance()

    # -- operator input ------------------------------------------------------------------------

    def execute(self, text: str) -> Reply:
        """Parse and carry out one line; it and the reply are logged."""
        with self.lock:
            try:
                command = parse_command(text, self.labels, len(self.scenario.cameras))
                message, events = self._carry_out(command)
                reply = Reply(True, message, command)
            except HarpsError as exc:  # a refusal: the message says what to do instead
                reply, events = Reply(False, str(exc)), []
            except Exception as exc:  # a bug: say so, and keep the trial (and its log) going
                reply, events = Reply(False, f"internal error, please report it ({type(exc).__name__}: {exc})", bug=True), []
            self._log(CommandEntered(self.t, text, reply.ok, reply.message))
            if not reply.ok:
                self._feed("error", f"{text}: {reply.message}")
            self._write(events)
            self._publish()
            return reply

    def _carry_out(self, command: Command) -> tuple[str, list[Event]]:
        """What ``command`` does: (the reply, the session's events). Raises with what to do instead."""
        if isinstance(command, _TRIAL_COMMANDS) and self.session.finished:
            raise SessionError("the trial is over: sketches, statements and answers no longer reach the robot")
        if isinstance(command, SketchCommand):
            return self._sketch(command.label, list(command.points), command.speed_factor)
        if isinstance(command, VertexCommand):
            self._check_on_map(command.x, command.y)
            self.draft.append((command.x, command.y))
            return f"vertex {len(self.draft)} at {command.x:g}, {command.y:g}", []
        if isinstance(command, DoneCommand):
            if len(self.draft) < 3:
                raise SessionError(f"the sketch has {len(self.draft)} vertices: add at least 3 with 'v X Y' first")
            return self._sketch(command.label, list(self.draft), command.speed_factor)
        if isinstance(command, UndoCommand):
            if not self.draft:
                raise SessionError("no vertex to undo: the sketch is empty")
            x, y = self.draft.pop()
            return f"removed vertex {x:g}, {y:g}; {len(self.draft)} left", []
        if isinstance(command, CancelCommand):
            if not self.draft:
                raise SessionError("no sketch is being drawn")
            n = len(self.draft)
            self.draft.clear()
            return f"sketch cancelled ({n} vertices dropped)", []
        if isinstance(command, StatementCommand):
            events = self.session.submit_statement(command.statement)
            return f"told the robot: {command.statement.render()}", events
        if isinstance(command, AnswerCommand):
            events = self.session.submit_answer(command.answer)
            return f"answered {events[0].answer}" if events else "answered", events
        if isinstance(command, CameraCommand):
            self.camera = command.index
            self._log(CameraSwitched(self.t, command.index, self.camera_name))
            return f"camera {command.index}: {self.camera_name}", []
        if isinstance(command, ClockCommand):
            if command.action == "pause":
                self.paused = True
            elif command.action == "resume":
                self.paused = False
            else:
                self.speed = command.speed
            return ("paused" if self.paused else "running") + f" at {self.speed:g}x", []
        if isinstance(command, ViewCommand) and command.action == "heatmap":
            self.heatmap = not self.heatmap
            return "belief heatmap " + ("shown" if self.heatmap else "hidden"), []
        assert isinstance(command, ViewCommand)
        return command.action, []

    def _check_on_map(self, x: float, y: float) -> None:
        area = self.scenario.area
        if not (0 <= x <= area.width and 0 <= y <= area.height):
            raise SessionError(f"vertex {x:g}, {y:g} is off the map (0..{area.width:g} x 0..{area.height:g})")

    def _sketch(self, label: str, points: list[tuple[float, float]], speed: float | None) -> tuple[str, list[Event]]:
        sketch = make_sketch(label, np.asarray(points, dtype=np.float64), self.scenario.sketch, self.scenario.area, speed)
        events = self.session.submit_sketch(sketch)
        self.draft.clear()
        meta = "" if speed is None else f", walking speed x{speed:g}"
        return f"sketch {sketch.label!r} added ({len(sketch.vertices)} vertices{meta})", events

    def answer_survey(self, items: list[tuple[SurveyItem, float | None]]) -> None:
        """Log the end-of-trial questionnaire (each item and its value, None = not applicable)."""
        with self.lock:
            for item, value in items:
                self._log(SurveyAnswered(self.t, item.instrument, item.scale, item.text, value))
            self.survey_done = True
            self._feed("info", "questionnaire saved")

    def close(self) -> None:
        """End the trial if it still runs ("stopped") and finish the log. Safe to call twice."""
        with self.lock:
            if self.recorder.closed:
                return
            self._write(self.session.stop())
            self._publish()
            self.recorder.close()

    # -- events -> log and screen state --------------------------------------------------------

    def _log(self, event: Event) -> None:
        if not self.recorder.closed:
            self.recorder.write(event)

    def _feed(self, kind: str, text: str) -> None:
        self.feed.append(FeedLine(self.t, kind, text))

    def _write(self, events: list[Event]) -> None:
        for event in events:
            self._log(event)
            self._absorb(event)

    def _absorb(self, event: Event) -> None:
        if isinstance(event, DroneState):
            self.drone = event
            self.trail.append((event.x, event.y))
        elif isinstance(event, Truth):
            self.truth = event
        elif isinstance(event, BeliefSummary):
            self.belief = event
        elif isinstance(event, Decision):
            self.decision = event
        elif isinstance(event, QuestionAsked):
            self._feed("robot", f"robot asks: {event.text}")
        elif isinstance(event, AnswerGiven):
            said = {"yes": "yes", "no": "no", "null": "no answer (null)"}[event.answer]
            self._feed("answer", f"answer: {said}")
        elif isinstance(event, StatementMade):
            self._feed("operator", f"you said: {event.text}")
        elif isinstance(event, SketchAdded):
            self._feed("sketch", f"sketch {event.label} added (codebook v{event.codebook_version})")
        elif isinstance(event, TrialEnded):
            text = {"capture": f"TARGET CAPTURED at {event.t:.0f} s", "timeout": f"flight time over at {event.t:.0f} s",
                    "stopped": f"session stopped at {event.t:.0f} s"}[event.reason]
            self._feed("end", text)
