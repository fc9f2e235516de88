"""One trial of human-assisted search (paper Algorithm 2), advanced one simulated second at a time.

Each decision the planner picks a move and perhaps a question; the drone flies it while the
per-second filter fuses its sensor readings, and whatever the human does meanwhile (answers,
volunteered statements, new sketches) is fused the second it happens. A new sketch gives a new
codebook and model version at once; the planner sees its questions from the next decision on.
While an action executes, the next decision is planned ahead (:mod:`harps.core.domain.predictive`), and the
robot acts at once from the plan for the observation that came. Capture or the flight-time
limit ends the trial.

The session does no I/O and knows no UI: :meth:`Session.step` advances one simulated second and
returns the events of that second (:mod:`harps.core.mission.events`), which the recorder logs and the console
draws. Batch trials call it as fast as the CPU allows; the console paces it with a clock and
feeds the operator's input through :meth:`submit_sketch`, :meth:`submit_statement` and
:meth:`submit_answer`. The mode decides what the human may do:

==========  ========  ==================  ====================
mode        sketches  answers questions   volunteers statements
==========  ========  ==================  ====================
robot       no        no                  no
active      yes       yes                 no
passive     yes       no (none asked)     yes
both        yes       yes                 yes
==========  ========  ==================  ====================
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from harps.core.domain.codebook import Codebook, Sketch, relation_truth
from harps.core.domain.dynamics import MODE, MODE_NAMES, ROAD, TARGET_X, TARGET_Y
from harps.core.domain.flight import (
    REC_DRONE_X,
    REC_DRONE_Y,
    REC_HEADING_X,
    REC_HEADING_Y,
    REC_MODE,
    REC_TARGET_X,
    REC_TARGET_Y,
    REC_TIME,
    REC_ZONE,
)
from harps.core.domain.geometry import bearing_deg
from harps.core.domain.model import HarpsModel, observation, toward_target_rollout
from harps.core.domain.predictive import DecisionMaker, Forecast, Plan
from harps.core.domain.scenario import Scenario
from harps.core.domain.sensors import ANSWER_NAMES, NO, NULL, YES
from harps.core.domain.softmax import RELATIONS
from harps.core.domain.statements import Statement
from harps.core.domain.target_filter import TargetFilter
from harps.core.errors import SessionError, SettingError, SketchError
from harps.core.mission.events import (
    AnswerGiven,
    BeliefGrid,
    BeliefSummary,
    Decision,
    DroneState,
    Event,
    QuestionAsked,
    SketchAdded,
    StatementMade,
    TrialEnded,
    TrialStarted,
    Truth,
)
from harps.core.pomdp.belief import ParticleBelief, UpdateReport
from harps.core.pomdp.pomcp import PlannerConfig
from harps.core.pomdp.seeding import spawn_streams
from harps.core.sim.human import SimulatedHuman, SimulatedHumanConfig
from harps.core.sim.world import Flight, World

Mode = Literal["robot", "active", "passive", "both"]
MODES: dict[str, tuple[bool, bool, bool]] = {
    "robot": (False, False, False),
    "active": (True, True, False),
    "passive": (True, False, True),
    "both": (True, True, True),
}
"""mode -> (may sketch, is asked questions, may volunteer statements)."""


@dataclass(frozen=True)
class SessionConfig:
    """How a trial is run: who may do what and how the robot plans."""

    mode: Mode = "both"
    """robot, active, passive or both (see the module docstring)."""
    human: Literal["sim", "none", "operator"] = "sim"
    """Who the human is: the simulated operator, nobody, or a person at the console."""
    planner: Literal["predictive", "blind"] = "predictive"
    """Plan the next decision during the action per possible observation, or on the dynamics alone."""
    simulations: int = 2000
    """POMCP simulations per decision (split over the forecast observations when predictive)."""
    particles: int = 10_000
    """Belief particles."""
    max_depth: int = 20
    """Actions per simulation, tree and rollout (about 200 simulated seconds)."""
    exploration: float = 100.0
    """UCB1 exploration constant (the capture reward's scale)."""
    backup: Literal["mean", "max"] = "mean"
    """POMCP value backup."""
    action_selection: Literal["value", "visits"] = "value"
    """Act on the root action of highest value, or the most visited one."""
    rollout: Literal["greedy", "random"] = "greedy"
    """Rollout policy: fly at the simulated target (mostly), or random moves. Measured on seeds 1-60 at
    1000 simulations: greedy captured 0.93 with the simulated operator and 0.75 without, random 0.88
    and 0.77 (2000 simulations, greedy: 0.95 and 0.78)."""
    min_branch_probability: float = 0.02
    """Forecast observations less likely than this get no plan of their own."""
    grid_cells: int = 40
    """Columns and rows of the belief heatmap logged at each decision."""
    human_model: SimulatedHumanConfig = field(default_factory=SimulatedHumanConfig)
    """The simulated operator (used when ``human`` is "sim")."""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise SettingError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.human not in ("sim", "none", "operator"):
            raise SettingError(f"human must be sim, none or operator, got {self.human!r}")
        if self.simulations < 1 or self.particles < 1 or self.max_depth < 1 or self.grid_cells < 1:
            raise SettingError("simulations, particles, max_depth and grid_cells must be at least 1")

    def to_dict(self) -> dict:
        """JSON-ready configuration for the log's metadata."""
        return asdict(self)


@dataclass
class _PendingQuestion:
    question_id: int
    text: str
    asked_t: float
    decision: int
    answer: int | None = None  # the simulated human's answer, known when asked
    due_t: float = math.inf


def _label_questions(codebook: Codebook, label: str) -> list[int]:
    """Question ids of the six relations of a sketch, in RELATIONS order (see Codebook.questions)."""
    index = next(i for i, sk in enumerate(codebook.sketches) if sk.label == label)
    return [1 + len(RELATIONS) * index + r for r in range(len(RELATIONS))]


class Session:
    """One trial: the true world, the simulated or real human, the filter and the planner."""

    def __init__(self, scenario: Scenario, config: SessionConfig | None = None, seed: int = 0) -> None:
        self.scenario = scenario
        self.config = c = config or SessionConfig()
        self.seed = int(seed)
        self.streams = spawn_streams(self.seed)
        may_sketch, asks, tells = MODES[c.mode]
        if c.human == "none":
            may_sketch = asks = tells = False
        self.may_sketch, self.asks, self.tells = may_sketch, asks, tells
        self.world = World(scenario, self.streams["world"])
        self.human = (SimulatedHuman(scenario, c.human_model, self.streams["human"])
                      if c.human == "sim" and (may_sketch or asks or tells) else None)
        self.codebook = Codebook()
        self.model = HarpsModel(scenario, self.codebook, questions_enabled=asks)
        self.belief = ParticleBelief.from_model(self.model, c.particles, self.streams["filter"])
        self.tracker = TargetFilter(self.model)
        self.decider = DecisionMaker(
            PlannerConfig(simulations=c.simulations, exploration=c.exploration, backup=c.backup, max_depth=c.max_depth,
                          action_selection=c.action_selection, reuse_tree=False),
            kind=c.planner, min_branch_probability=c.min_branch_probability,
            rollout=toward_target_rollout if c.rollout == "greedy" else None,
        )
        self._flight: Flight | None = None
        self._plan: Plan | None = None
        self._cursor = 0
        self._prev_t = 0.0
        self._forecast: Forecast | None = None
        self._last_observation: int | None = None
        self._pending: _PendingQuestion | None = None
        self._answer_code = NULL
        self._started = False
        self.ended: TrialEnded | None = None
        self.decisions = self.questions = self.answers = self.statements = self.sketches = 0
        self.forecast_simulations = 0

    # -- state -----------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since the start: the last second stepped through.

        (The world computes a whole flight when it starts, so its own clock runs ahead during one.)
        """
        return self._prev_t if self._flight is not None else self.world.time

    @property
    def action_end(self) -> float | None:
        """Simulated second at which the action under way ends (when an unanswered question
        becomes Null); None between actions."""
        return None if self._flight is None else float(self._flight.record[-1, REC_TIME])

    @property
    def finished(self) -> bool:
        """True once the trial has ended."""
        return self.ended is not None

    @property
    def pending_question(self) -> tuple[int, str, float] | None:
        """(question id, text, asked at) of the question awaiting an answer, or None."""
        p = self._pending
        return None if p is None else (p.question_id, p.text, p.asked_t)

    def question_truth(self, question_id: int) -> float:
        """The relation model of question ``question_id`` at the true target now (what a perfectly
        informed operator would go by: above 0.5 means "yes"). For scripted operators and tests."""
        return self._truth(question_id)

    def _target_now(self) -> tuple[float, float, int]:
        """The true target at the current second of the flight (or the world's state between flights)."""
        if self._flight is not None and self._cursor > 0:
            row = self._flight.record[self._cursor - 1]
            return float(row[REC_TARGET_X]), float(row[REC_TARGET_Y]), int(row[REC_MODE])
        return self.world.target

    def _truth(self, question: int) -> float:
        x, y, mode = self._target_now()
        # The model packs the codebook it was built with, which is always the current one.
        return float(relation_truth(self.model.params.semantic, int(question), x, y, float(mode)))

    def _label_truths(self, label: str) -> list[float]:
        return [self._truth(q) for q in _label_questions(self.codebook, label)]

    def _belief_event(self, t: float, update: str, report: UpdateReport | None) -> BeliefSummary:
        b = self.belief
        xy = b.states[:, [TARGET_X, TARGET_Y]]
        mean = b.weights @ xy
        centred = xy - mean
        cov = (centred * b.weights[:, None]).T @ centred
        p_road = min(1.0, float(b.weights[b.states[:, MODE] == ROAD].sum()))  # the sum may round above 1
        return BeliefSummary(
            t, float(mean[0]), float(mean[1]), float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1]),
            float(math.sqrt(max(cov[0, 0] + cov[1, 1], 0.0))), b.ess(), p_road, update,
            0 if report is None else int(report.reinvigorated), False if report is None else bool(report.observation_discarded),
        )

    def _grid_event(self, t: float) -> BeliefGrid:
        n = self.config.grid_cells
        area = self.scenario.area
        hist, _, _ = np.histogram2d(self.belief.states[:, TARGET_X], self.belief.states[:, TARGET_Y], bins=n,
                                    range=[[0.0, area.width], [0.0, area.height]], weights=self.belief.weights)
        return BeliefGrid(t, n, n, float(area.width / n), [float(v) for v in hist.T.ravel()])

    # -- the loop ----------------------------------------------------------------------------

    def start(self) -> list[Event]:
        """The trial's first events (call once; :meth:`step` calls it if needed)."""
        if self._started:
            return []
        self._started = True
        c = self.config
        return [TrialStarted(0.0, c.mode, c.planner, self.seed, self.scenario.name, c.human),
                self._belief_event(0.0, "start", None)]

    def step(self) -> list[Event]:
        """Advance one simulated second; the events it produced (none once the trial is over)."""
        events = self.start()
        if self.finished:
            return events
        if self._flight is None:
            events.extend(self._decide())
        events.extend(self._second())
        return events

    def run(self, sink: Callable[[Event], None] | None = None) -> TrialEnded:
        """Step until the trial ends, handing every event to ``sink``; the final event."""
        while not self.finished:
            for event in self.step():
                if sink is not None:
                    sink(event)
        assert self.ended is not None
        return self.ended

    def stop(self) -> list[Event]:
        """End the trial now (the operator quit, or a signal): the closing event."""
        if self.finished:
            return []
        return [self._end("stopped", self.time)]

    def summary(self) -> dict:
        """The trial's figures (the contract of ``harps sim --json``)."""
        e = self.ended
        return {
            "captured": bool(e.captured) if e else False,
            "time_to_capture_s": e.time_to_capture_s if e else None,
            "reason": e.reason if e else None,
            "duration_s": e.t if e else self.time,
            "decisions": self.decisions,
            "questions": self.questions,
            "answers": self.answers,
            "statements": self.statements,
            "sketches": self.sketches,
            "seed": self.seed,
            "mode": self.config.mode,
            "human": self.config.human,
            "planner": self.config.planner,
        }

    # -- decisions ---------------------------------------------------------------------------

    def _decide(self) -> list[Event]:
        t = self.time
        node = self.world.drone_node
        plan = None
        if self._forecast is not None and self._last_observation is not None:
            plan = self._forecast.plan_for(self._last_observation, self.codebook.version)
        if plan is None:
            plan = self.decider.plan_now(self.model, self.belief, self.streams["planner"])
        self.model = plan.model
        self.tracker.model = plan.model
        parts = plan.model.parts(plan.action, node)
        info = plan.info
        events: list[Event] = [self._grid_event(t)]
        ranked = info.ranked_actions()[:5]
        top = [f"{plan.model.describe(a, node)}: {v:.1f} ({n})" for a, n, v in ranked]
        value = float(info.values[plan.action])
        events.append(Decision(
            t, self.decisions, node, parts.destination, -1 if parts.question_id is None else int(parts.question_id),
            "" if parts.question is None else parts.question.render(), plan.source, int(info.simulations),
            float(info.elapsed_s), int(info.tree_depth), value, top, [int(q) for q in plan.model.offered],
            self.codebook.version,
        ))
        self._answer_code = NULL
        if parts.question_id is not None:
            text = parts.question.render()
            self._pending = _PendingQuestion(int(parts.question_id), text, t, self.decisions)
            self.questions += 1
            events.append(QuestionAsked(t, int(parts.question_id), text, self.decisions))
        self.decisions += 1
        self._plan = plan
        reply = None
        if self._pending is not None and self.human is not None:
            reply = self.human.answer(self._truth(self._pending.question_id))  # judged on the target as asked
        self._flight = self.world.fly_to(parts.destination)
        self._cursor = 0
        self._prev_t = t
        if self._pending is not None and reply is not None:
            answer, latency = reply
            end = float(self._flight.record[-1, REC_TIME])
            self._pending.answer = answer
            self._pending.due_t = min(t + max(latency, 1.0), end) if answer != NULL else math.inf
        # The next decision is planned while this action executes.
        self._forecast = self.decider.forecast(plan.model, self.belief, plan.action, self.streams["planner"])
        self.forecast_simulations += self._forecast.simulations
        return events

    # -- one second of a flight --------------------------------------------------------------

    def _second(self) -> list[Event]:
        flight = self._flight
        assert flight is not None
        row = flight.record[self._cursor]
        reading = int(flight.readings[self._cursor])
        t = float(row[REC_TIME])
        last = self._cursor == len(flight.record) - 1
        self._cursor += 1
        events: list[Event] = []
        hx, hy = float(row[REC_HEADING_X]), float(row[REC_HEADING_Y])
        pose = (float(row[REC_DRONE_X]), float(row[REC_DRONE_Y]), hx, hy)
        survived = not (last and flight.captured)
        self.belief, report = self.tracker.observe_second(self.belief, t - self._prev_t, t, pose, reading,
                                                          self.streams["filter"], survived=survived)
        self._prev_t = t
        left = float(self.scenario.drone.flight_time_s) - t
        events.append(DroneState(t, pose[0], pose[1], bearing_deg(hx, hy), flight.speed, flight.destination, reading, left))
        events.append(Truth(t, float(row[REC_TARGET_X]), float(row[REC_TARGET_Y]), MODE_NAMES[int(row[REC_MODE])],
                            int(row[REC_ZONE])))
        events.append(self._belief_event(t, "second", report))
        if last and (flight.captured or flight.timed_out):
            self._close_question(t, events)
            events.append(self._end("capture" if flight.captured else "timeout", t))
            return events
        events.extend(self._human_second(t))
        if last:
            self._close_question(t, events)
            self.belief = self.tracker.arrive(self.belief, flight.destination)
            assert self._plan is not None
            self._last_observation = observation(int(flight.readings.max()), self._answer_code)
            self._flight = None
        return events

    def _human_second(self, t: float) -> list[Event]:
        """What the simulated human does in this second."""
        events: list[Event] = []
        h = self.human
        if h is None:
            return events
        p = self._pending
        if p is not None and p.answer is not None and t >= p.due_t:
            events.extend(self._take_answer(p.answer, t, "sim"))
        if self.tells:
            x, y, mode = self._target_now()
            statement = h.statement(t, self.codebook, (x, y), mode == ROAD, self._label_truths)
            if statement is not None:
                events.extend(self._take_statement(statement, t, "sim"))
        if self.may_sketch:
            sketch = h.sketch(t, self.codebook)
            if sketch is not None:
                events.extend(self._take_sketch(sketch, t, "sim"))
        return events

    def _close_question(self, t: float, events: list[Event]) -> None:
        """At the end of the action: a question still unanswered is logged as Null."""
        p = self._pending
        if p is not None:
            events.extend(self._take_answer(NULL, t, "timeout"))

    # -- fusing what the human said ----------------------------------------------------------

    def _take_answer(self, answer: int, t: float, source: str) -> list[Event]:
        p = self._pending
        assert p is not None
        self._pending = None
        q = self.codebook.questions()[p.question_id]
        truths = [] if q.label is None else self._label_truths(q.label)
        x, y, _ = self._target_now()
        events: list[Event] = [AnswerGiven(t, p.question_id, p.text, ANSWER_NAMES[answer], t - p.asked_t, q.relation,
                                           q.label or "", self._truth(p.question_id), truths, x, y)]
        self._answer_code = answer
        if answer in (YES, NO):
            self.answers += 1
            # The answer is about the codebook it was asked under; a sketch since then renumbers nothing.
            self.belief, report = self.tracker.fuse_answer(self.belief, p.question_id, answer, self.streams["filter"])
            events.append(self._belief_event(t, "answer", report))
        return events

    def _take_statement(self, statement: Statement, t: float, source: str) -> list[Event]:
        qid = self.codebook.question_id(statement.question)
        h = self.scenario.human
        accuracy = h.assumed_accuracy
        if statement.hedged:
            accuracy = 0.5 + h.hedge_factor * (accuracy - 0.5)
        truths = [] if statement.label is None else self._label_truths(statement.label)
        x, y, _ = self._target_now()
        self.statements += 1
        events: list[Event] = [StatementMade(t, statement.render(), statement.relation, statement.label or "",
                                             statement.negated, statement.hedged, source, self._truth(qid), truths, x, y)]
        self.belief, report = self.tracker.fuse_statement(self.belief, qid, statement.holds, accuracy, self.streams["filter"])
        events.append(self._belief_event(t, "statement", report))
        return events

    def _take_sketch(self, sketch: Sketch, t: float, source: str) -> list[Event]:
        self.codebook = self.codebook.add(sketch)
        self.model = self.model.with_codebook(self.codebook)
        self.tracker.model = self.model
        self.sketches += 1
        return [SketchAdded(t, sketch.label, [float(v) for v in sketch.points.ravel()],
                            [float(v) for v in sketch.hull.ravel()], [float(v) for v in sketch.vertices.ravel()],
                            sketch.speed_factor, self.codebook.version, source)]

    # -- operator input (the console) --------------------------------------------------------

    def submit_sketch(self, sketch: Sketch) -> list[Event]:
        """An operator's sketch; :class:`SessionError` when the mode forbids it or the label is taken."""
        if not self.may_sketch:
            raise SessionError(f"sketches are not part of {self.config.mode!r} mode")
        try:
            return self._take_sketch(sketch, self.time, "operator")
        except SketchError as exc:
            raise SessionError(str(exc)) from None

    def submit_statement(self, statement: Statement) -> list[Event]:
        """An operator's statement; :class:`SessionError` when the mode forbids statements."""
        if not self.tells:
            raise SessionError(f"statements are not part of {self.config.mode!r} mode")
        return self._take_statement(statement, self.time, "operator")

    def submit_answer(self, answer: int) -> list[Event]:
        """The operator's Yes, No or Null to the pending question; :class:`SessionError` when none is pending."""
        if self._pending is None:
            raise SessionError("no question is waiting for an answer")
        if answer not in (YES, NO, NULL):
            raise SessionError("answer yes, no or don't know")
        return self._take_answer(int(answer), self.time, "operator")

    # -- the end -----------------------------------------------------------------------------

    def _end(self, reason: str, t: float) -> TrialEnded:
        captured = reason == "capture"
        self.ended = TrialEnded(t, reason, captured, t if captured else None, self.decisions, self.questions,
                                self.answers, self.statements, self.sketches)
        return self.ended
