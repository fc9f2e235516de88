"""A console session: the trial, its log, and what the operator's screen shows, without any UI.

:class:`ConsoleSession` is shared by the live console (:mod:`harps.console.app`), ``harps script``
and the tests. It owns the :class:`~harps.core.mission.session.Session` and its
:class:`~harps.core.mission.recording.Recorder` and keeps the operator-side state: the sketch
being drawn, the camera shown, the clock (paused, speed), the event feed, the drone's path and
the latest telemetry. Every operator action arrives
as one line of text (:func:`harps.console.commands.parse_command`); map shortcuts are turned into the
same lines, so every action is logged on ``/harps/command`` with what the console replied.

Thread safety: the console steps the session in a worker thread while the operator types, so
:meth:`advance`, :meth:`execute` and :meth:`answer_survey` take one lock (the MCAP writer is not
thread-safe either) and, before releasing it, publish a new :class:`ConsoleView`: an immutable
snapshot of everything the screen draws. The screen reads only that snapshot, so it never sees
a session in the middle of a step (the session's clock runs ahead inside a flight). Nothing here
paces time: the caller decides when to :meth:`advance`, which is what makes scripted trials
deterministic.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from harps.console.commands import (
    AnswerCommand,
    CameraCommand,
    CancelCommand,
    ClockCommand,
    Command,
    DoneCommand,
    RemoveCommand,
    SketchCommand,
    StatementCommand,
    UndoCommand,
    VertexCommand,
    ViewCommand,
    line_kind,
    parse_command,
)
from harps.core.domain.codebook import Sketch, make_sketch
from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.scenario import Scenario
from harps.core.errors import HarpsError, SessionError
from harps.core.mission.asking import OUTCOMES, outcome_phrase
from harps.core.mission.decisions import Anytime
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
    SketchRetired,
    StatementMade,
    SurveyAnswered,
    TrialEnded,
    Truth,
)
from harps.core.mission.recording import Recorder
from harps.core.mission.session import Session, SessionConfig
from harps.core.mission.survey import SurveyItem
from harps.core.mission.trial import TrialSpec, session_metadata
from harps.core.mission.warmup import PlannerWarmup

CONTRADICTION = 0.05
"""A statement the belief found less likely than this is sent with a warning that it contradicts it."""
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


_TRIAL_COMMANDS = (
    SketchCommand,
    VertexCommand,
    DoneCommand,
    UndoCommand,
    CancelCommand,
    RemoveCommand,
    StatementCommand,
    AnswerCommand,
)
"""Commands that change what the robot is told: refused once the trial is over."""


@dataclass(frozen=True)
class FeedLine:
    """One line of the event feed."""

    t: float
    kind: str
    """robot, operator, answer, sketch, error, info or end (the screen styles by it)."""
    text: str


@dataclass(frozen=True)
class MissionFigures:
    """What the end-of-mission summary reports (counted as the events came)."""

    questions: int = 0
    """Questions the robot asked."""
    outcomes: tuple[tuple[str, int], ...] = ()
    """(outcome, count) of how they ended: yes, no, dont_know, no_answer (see ``asking``)."""
    right_answers: int = 0
    """Yes or No answers that agreed with the truth when asked (relation model above or below 0.5)."""
    statements: int = 0
    right_statements: int = 0
    """Statements that agreed with the truth when made."""
    sketches: int = 0
    distance_m: float = 0.0
    """How far the drone flew."""
    first_seen_s: float | None = None
    """When the drone's sensor first detected the target (None: never), so a miss says whether the
    search or the interception failed."""


@dataclass(frozen=True)
class ConsoleView:
    """What the screen may read of the session: one consistent snapshot, published under the lock."""

    t: float
    """Simulated seconds so far."""
    action_end: float | None
    """Simulated second the action under way ends, or None."""
    pending: tuple[int, str, float] | None
    """(question id, text, asked at) of the question waiting for an answer, or None."""
    question_expires: float | None
    """Simulated second the pending question's answer window closes, or None."""
    labels: tuple[str, ...]
    """Labels of the sketches in the codebook."""
    sketches: tuple[tuple[str, np.ndarray], ...]
    """(label, reduced polygon) of every sketch in the codebook."""
    finished: bool
    """The trial is over (captured, out of time, or stopped)."""
    ended: TrialEnded | None
    """How it ended."""
    xy: np.ndarray
    """The belief's target positions (n, 2)."""
    weights: np.ndarray
    """Their weights."""
    draft: tuple[tuple[float, float], ...]
    """Vertices of the sketch being drawn."""
    camera: int
    """The camera shown: 1..N, or 0 for the drone's."""
    paused: bool
    """The clock is stopped."""
    speed: float
    """Simulated seconds per wall second."""
    heatmap: bool
    """The belief heatmap is shown on the map."""
    feed: tuple[FeedLine, ...]
    """The event feed, oldest first."""
    trail: tuple[tuple[float, float], ...]
    """The drone's path, oldest first."""
    drone: DroneState
    """The drone's latest state."""
    truth: Truth | None
    """The target's latest true state (for the cameras)."""
    belief: BeliefSummary | None
    """The latest belief summary."""
    decision: Decision | None
    """The latest decision."""
    survey_done: bool
    """The end-of-trial questionnaire was saved."""
    planner_compiling: bool = False
    """The planner is still being compiled (a first start): the belief heuristic decides meanwhile."""
    feed_count: int = 0
    """Feed lines ever added (the feed keeps the last FEED_LINES): a scrolled-back view stays put."""
    figures: MissionFigures = MissionFigures()
    """The mission's figures so far."""
    target_path: tuple[tuple[float, float], ...] = ()
    """The target's true path: empty until the trial is over (the operator never sees the truth before)."""


def sketch_changes(sketch: Sketch) -> str:
    """What became of the drawn points, when the robot's polygon is not simply them: the convex
    hull of a concave or crossing outline (points inside it dropped), and fewer vertices."""
    drawn = len(sketch.points)
    notes = []
    if len(sketch.hull) < drawn:
        notes.append(
            f"drawn as its convex hull: {drawn - len(sketch.hull)} of your {drawn} points were inside it or repeated"
        )
    elif not _same_cycle(sketch.points, sketch.hull):
        notes.append("your outline crossed itself: drawn as its convex hull")
    if len(sketch.vertices) < len(sketch.hull):
        notes.append(f"reduced from {len(sketch.hull)} to {len(sketch.vertices)} vertices")
    return "; " + "; ".join(notes) if notes else ""


def _same_cycle(points: np.ndarray, hull: np.ndarray) -> bool:
    """The drawn points go round in the hull's order (either way, from any start)."""
    order = [int(np.flatnonzero((hull == p).all(axis=1))[0]) for p in points]
    n = len(order)
    steps = {(order[(k + 1) % n] - order[k]) % n for k in range(n)}
    return steps in ({1}, {n - 1})


class ConsoleSession:
    """A trial with an operator at the console, logged to ``log_path``."""

    def __init__(
        self,
        scenario: Scenario,
        spec: TrialSpec,
        log_path: str | Path,
        *,
        start_ns: int | None = None,
        speed: float = 1.0,
        anytime: bool = False,
        sims_cap: int | None = None,
    ) -> None:
        """``anytime``: the robot plans ahead for as long as each action takes on the wall clock
        (the live console; the session's simulation budget is the floor, ``sims_cap`` the cap).
        Off, it plans with the simulation budget alone, so a scripted trial is deterministic."""
        if spec.session.human != "operator":
            spec = replace(spec, session=replace(spec.session, human="operator"))
        self.scenario = scenario
        self.spec = spec
        self.config: SessionConfig = spec.session
        self._speed = float(speed)
        planning = Anytime(lambda: 1.0 / self._speed, cap=sims_cap) if anytime else None
        # Live only: the planner compiles in a child process meanwhile (a scripted run stays exact).
        self.warmup = PlannerWarmup() if anytime and spec.session.policy == "pomcp" else None
        standby = None if self.warmup is None else self.warmup.busy
        self.session = Session(scenario, spec.session, seed=spec.seed, anytime=planning, standby=standby)
        self.wall_answer_window = anytime
        """The answer window is the scenario's in wall-clock seconds (the live console): at 2x a
        question stays open for twice the simulated time, the same time for the person reading it.
        Off (scripted trials), it is in simulated seconds, so a script is exact."""
        self._pace_answer_window()
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        self.log_path = Path(log_path)
        metadata = session_metadata(spec, scenario)
        metadata["config"]["planning"] = (
            {"budget": "wall clock", "floor": spec.session.simulations, "cap": sims_cap, "margin_s": planning.margin_s}
            if planning is not None
            else {"budget": "simulations", "simulations": spec.session.simulations}
        )
        self.log_error: str | None = None
        """Why the log stopped being written (a full disk), or None while it is."""
        self.recorder = Recorder(
            self.log_path,
            metadata,
            self.start_ns,
            roads=(scenario.node_array, scenario.edge_array),
            console=True,
            cone=(scenario.sensor.cone_deg, scenario.sensor.detect_m),
        )
        self.lock = threading.RLock()
        # Operator-side state: changed only with the lock held, read by the screen only through the view.
        self._draft: list[tuple[float, float]] = []
        self._camera = 1 if scenario.cameras else 0
        self._paused = False
        self._heatmap = True
        self._feed: deque[FeedLine] = deque(maxlen=FEED_LINES)
        self._feed_count = 0
        self._warmup_told = False
        self._trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_POINTS)
        self._target_trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_POINTS)
        self._outcomes: dict[str, int] = {}
        self._right = {"answers": 0, "statements": 0}
        """Yes/No answers and statements that agreed with the truth they were about."""
        self._distance = 0.0
        start = self.session.world.start_node
        x, y = scenario.roads.nodes[start]
        self._drone = DroneState(0.0, float(x), float(y), 0.0, 0.0, start, 0, float(scenario.drone.flight_time_s))
        self._truth: Truth | None = None
        self._belief: BeliefSummary | None = None
        self._decision: Decision | None = None
        self._survey_done = False
        with self.lock:
            self._write(self.session.start())
            self._publish()

    # -- what the screen reads ----------------------------------------------------------------

    @property
    def view(self) -> ConsoleView:
        """The latest snapshot of everything the screen draws (take it once per frame)."""
        return self._view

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
        """How the trial ended, once it has."""
        return self._view.ended

    @property
    def labels(self) -> tuple[str, ...]:
        """Labels of the sketches in the codebook."""
        return self._view.labels

    @property
    def draft(self) -> tuple[tuple[float, float], ...]:
        """Vertices of the sketch being drawn."""
        return self._view.draft

    @property
    def camera(self) -> int:
        """The camera shown (0: the drone's)."""
        return self._view.camera

    @property
    def paused(self) -> bool:
        """The clock is stopped."""
        return self._view.paused

    @property
    def speed(self) -> float:
        """Simulated seconds per wall second."""
        return self._view.speed

    @property
    def survey_done(self) -> bool:
        """The end-of-trial questionnaire was saved."""
        return self._view.survey_done

    @property
    def asks(self) -> bool:
        """The robot asks questions in this mode."""
        return self.session.asks

    def camera_name(self, camera: int | None = None) -> str:
        """The display name of ``camera`` (default: the one shown)."""
        index = self._view.camera if camera is None else camera
        return "Drone camera" if index == 0 else self.scenario.cameras[index - 1].name

    def _publish(self) -> None:
        """Take the screen's view of the session (call with the lock held)."""
        s = self.session
        b = s.belief
        xy, weights = b.states[:, [TARGET_X, TARGET_Y]], b.weights.copy()  # copies: the screen's own
        xy.setflags(write=False)
        weights.setflags(write=False)
        self._view = ConsoleView(
            t=s.time,
            action_end=s.action_end,
            pending=s.pending_question,
            question_expires=s.question_expires,
            planner_compiling=s.planning.standby is not None and s.time > 0,
            figures=self._figures(),
            target_path=tuple(self._target_trail) if s.finished else (),
            labels=s.codebook.labels,
            sketches=tuple((sk.label, sk.vertices) for sk in s.codebook.sketches),
            finished=s.finished,
            ended=s.ended,
            xy=xy,
            weights=weights,
            draft=tuple(self._draft),
            camera=self._camera,
            paused=self._paused,
            speed=self._speed,
            heatmap=self._heatmap,
            feed=tuple(self._feed),
            feed_count=self._feed_count,
            trail=tuple(self._trail),
            drone=self._drone,
            truth=self._truth,
            belief=self._belief,
            decision=self._decision,
            survey_done=self._survey_done,
        )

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
                self._check_mode(line_kind(text))
                command = parse_command(text, self.labels, len(self.scenario.cameras))
                message, events = self._carry_out(command)
                reply = Reply(True, message, command)
            except HarpsError as exc:  # a refusal: the message says what to do instead
                reply, events = Reply(False, str(exc)), []
            except Exception as exc:  # a bug: say so, and keep the trial (and its log) going
                reply, events = (
                    Reply(False, f"internal error, please report it ({type(exc).__name__}: {exc})", bug=True),
                    [],
                )
            self._log(CommandEntered(self.t, text, reply.ok, reply.message))
            if not reply.ok:
                self._feed_line("error", f"{text}: {reply.message}")
            self._write(events)
            self._publish()
            return reply

    def _check_mode(self, kind: str) -> None:
        """Refuse, naming the mode, what this mode does not let the operator do (before the line is
        parsed: a statement about an unknown sketch in robot mode is refused for the mode)."""
        s, mode = self.session, self.config.mode
        if kind == "drawing" and not s.may_sketch:
            raise SessionError(f"sketches are not part of {mode!r} mode")
        if kind == "statement" and not s.tells:
            raise SessionError(f"statements are not part of {mode!r} mode: the robot takes no volunteered information")
        if kind == "answer" and not s.asks:
            raise SessionError(f"questions are not part of {mode!r} mode: the robot asks nothing to answer")

    def _carry_out(self, command: Command) -> tuple[str, list[Event]]:
        """What ``command`` does: (the reply, the session's events). Raises with what to do instead."""
        if isinstance(command, _TRIAL_COMMANDS) and self.session.finished:
            raise SessionError("the trial is over: sketches, statements and answers no longer reach the robot")
        if isinstance(command, (SketchCommand, VertexCommand, DoneCommand, UndoCommand, CancelCommand)):
            return self._draw(command)
        if isinstance(command, (StatementCommand, RemoveCommand, AnswerCommand)):
            return self._tell(command)
        if isinstance(command, CameraCommand):
            self._camera = command.index
            name = self.camera_name(command.index)
            self._log(CameraSwitched(self.t, command.index, name))
            return f"camera {command.index}: {name}", []
        if isinstance(command, ClockCommand):
            return self._set_clock(command), []
        if isinstance(command, ViewCommand) and command.action == "heatmap":
            self._heatmap = not self._heatmap
            return "belief heatmap " + ("shown" if self._heatmap else "hidden"), []
        assert isinstance(command, ViewCommand)
        return command.action, []

    def _draw(
        self, command: SketchCommand | VertexCommand | DoneCommand | UndoCommand | CancelCommand
    ) -> tuple[str, list[Event]]:
        """A sketch in one line, or a step of drawing one vertex by vertex."""
        if isinstance(command, SketchCommand):
            return self._sketch(command.label, list(command.points), command.speed_factor)
        if isinstance(command, VertexCommand):
            self._check_on_map(command.x, command.y)
            self._draft.append((command.x, command.y))
            return f"vertex {len(self._draft)} at {command.x:g}, {command.y:g}", []
        if isinstance(command, DoneCommand):
            if len(self._draft) < 3:
                raise SessionError(f"the sketch has {len(self._draft)} vertices: add at least 3 with 'v X Y' first")
            return self._sketch(command.label, list(self._draft), command.speed_factor)
        if isinstance(command, UndoCommand):
            if not self._draft:
                raise SessionError("no vertex to undo: the sketch is empty")
            x, y = self._draft.pop()
            return f"removed vertex {x:g}, {y:g}; {len(self._draft)} left", []
        if not self._draft:
            raise SessionError("no sketch is being drawn")
        n = len(self._draft)
        self._draft.clear()
        return f"sketch cancelled ({n} {'vertex' if n == 1 else 'vertices'} dropped)", []

    def _tell(self, command: StatementCommand | RemoveCommand | AnswerCommand) -> tuple[str, list[Event]]:
        """A statement, a sketch's removal or an answer, handed to the session."""
        if isinstance(command, StatementCommand):
            events = self.session.submit_statement(command.statement)
            made = next(e for e in events if isinstance(e, StatementMade))
            told = f"told the robot: {command.statement.render()}"
            if made.belief_probability < CONTRADICTION:
                told += f" (the robot thought this had probability {made.belief_probability:.2f}; sent anyway)"
            return told, events
        if isinstance(command, RemoveCommand):
            events = self.session.submit_removal(command.label)
            label = next(e for e in events if isinstance(e, SketchRetired)).label
            return f"the robot no longer asks about {label!r} (your statements about it still count)", events
        events = self.session.submit_answer(command.answer)
        answered = next(e for e in events if isinstance(e, AnswerGiven))
        return f"answered: {outcome_phrase(answered.answer)}", events

    def _set_clock(self, command: ClockCommand) -> str:
        """Pause, resume or change the clock's speed; the reply."""
        if self.session.finished:
            raise SessionError("the trial is over: the clock has stopped for good")
        if command.action == "pause":
            self._paused = True
        elif command.action == "resume":
            self._paused = False
        elif command.action == "toggle":
            self._paused = not self._paused
        else:
            self._speed = float(command.speed)
            self._pace_answer_window()
        return ("paused" if self._paused else "running") + f" at {self._speed:g}x"

    def _pace_answer_window(self) -> None:
        """Set the window of the questions asked from now on (one already open keeps its own)."""
        if self.wall_answer_window:
            self.session.desk.window_s = self.scenario.questions.answer_window_s * self._speed

    def _check_on_map(self, x: float, y: float) -> None:
        area = self.scenario.area
        if not (0 <= x <= area.width and 0 <= y <= area.height):
            raise SessionError(f"vertex {x:g}, {y:g} is off the map (0..{area.width:g} x 0..{area.height:g})")

    def _sketch(self, label: str, points: list[tuple[float, float]], speed: float | None) -> tuple[str, list[Event]]:
        sketch = make_sketch(
            label, np.asarray(points, dtype=np.float64), self.scenario.sketch, self.scenario.area, speed
        )
        events = self.session.submit_sketch(sketch)
        self._draft.clear()
        meta = "" if speed is None else f", walking speed x{speed:g}"
        return f"sketch {sketch.label!r} added ({len(sketch.vertices)} vertices{meta}){sketch_changes(sketch)}", events

    def answer_survey(self, items: list[tuple[SurveyItem, float | None]]) -> None:
        """Log the end-of-trial questionnaire (each item and its value, None = not applicable)."""
        with self.lock:
            for item, value in items:
                self._log(SurveyAnswered(self.t, item.instrument, item.scale, item.text, value))
            self._survey_done = True
            self._feed_line("info", "questionnaire saved")
            self._publish()

    def close(self) -> None:
        """End the trial if it still runs ("stopped") and finish the log. Safe to call twice."""
        with self.lock:
            if self.recorder.closed:
                return
            self._write(self.session.stop())
            self._publish()
            with contextlib.suppress(OSError):  # the disk filled: the log keeps what reached it
                self.recorder.close()
            if self.warmup is not None:
                self.warmup.stop()

    def _figures(self) -> MissionFigures:
        tally = self.session.tally  # the session counts what it asked, was told and was drawn
        ordered = tuple((o, self._outcomes[o]) for o in OUTCOMES if o in self._outcomes)
        return MissionFigures(
            tally.questions, ordered, self._right["answers"], tally.statements, self._right["statements"],
            tally.sketches, self._distance, self.session.first_sighting_s,
        )  # fmt: skip

    # -- events -> log and screen state (with the lock held) -----------------------------------

    def _log(self, event: Event) -> None:
        if self.log_error is not None or self.recorder.closed:
            return
        try:
            self.recorder.write(event)
        except OSError as exc:  # a full disk must not end the mission: it goes on, unlogged, and says so
            self.log_error = f"{exc.filename or self.recorder.path}: {exc.strerror or exc}"
            self._feed_line(
                "error",
                f"the log cannot be written ({self.log_error}): the mission goes on unlogged;"
                " what was written so far stays readable",
            )

    def _feed_line(self, kind: str, text: str, t: float | None = None) -> None:
        """Add a feed line stamped ``t`` (an event's own time), or now."""
        self._feed.append(FeedLine(self.session.time if t is None else t, kind, text))
        self._feed_count += 1

    def _write(self, events: list[Event]) -> None:
        for event in events:
            self._log(event)
            self._absorb(event)

    def _absorb(self, event: Event) -> None:
        if isinstance(event, DroneState):
            self._distance += math.hypot(event.x - self._drone.x, event.y - self._drone.y)
            self._drone = event
            self._trail.append((event.x, event.y))
        elif isinstance(event, Truth):
            self._truth = event
            self._target_trail.append((event.target_x, event.target_y))
        elif isinstance(event, BeliefSummary):
            self._belief = event
            if event.update in ("answer", "statement") and (event.reinvigorated or event.discarded):
                if event.discarded:
                    told = f"the {event.update} contradicted all of the robot's belief and was ignored"
                elif event.collapsed:
                    told = (
                        f"the {event.update} left {event.ess_before:.0f} effective particles of the belief:"
                        f" {event.reinvigorated} fresh ones that fit it were drawn"
                    )
                else:
                    told = (
                        f"the {event.update} contradicted all of the robot's belief:"
                        f" {event.reinvigorated} fresh particles that fit it were drawn"
                    )
                self._feed_line("error", told, event.t)
        elif isinstance(event, Decision):
            self._decision = event
            if self.warmup is not None and self.warmup.failed is not None and not self._warmup_told:
                self._warmup_told = True
                self._feed_line(
                    "error",
                    f"the planner's warm-up process failed (exit {self.warmup.failed}): it compiles here,"
                    " so the first plans may take a while",
                    event.t,
                )
        elif isinstance(event, QuestionAsked):
            self._feed_line("robot", f"robot asks: {event.text}", event.t)
        elif isinstance(event, AnswerGiven):
            self._outcomes[event.answer] = self._outcomes.get(event.answer, 0) + 1
            p = event.truth_probability
            self._right["answers"] += (event.answer == "yes" and p > 0.5) or (event.answer == "no" and p < 0.5)
            self._feed_line("answer", f"answer: {outcome_phrase(event.answer)}", event.t)
        elif isinstance(event, StatementMade):
            self._right["statements"] += (event.truth_probability > 0.5) != event.negated
            self._feed_line("operator", f"you said: {event.text}", event.t)
        elif isinstance(event, SketchRetired):
            self._feed_line("sketch", f"no more questions about {event.label}", event.t)
        elif isinstance(event, SketchAdded):
            self._feed_line("sketch", f"sketch {event.label} added (codebook v{event.codebook_version})", event.t)
        elif isinstance(event, TrialEnded):
            text = {
                "capture": f"TARGET CAPTURED at {event.t:.0f} s",
                "timeout": f"flight time over at {event.t:.0f} s",
                "stopped": f"session stopped at {event.t:.0f} s",
            }[event.reason]
            self._feed_line("end", text, event.t)
