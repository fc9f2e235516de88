"""One trial of human-assisted search (paper Algorithm 2), advanced one simulated second at a time.

Each decision the planner picks a move and perhaps a question (never about a label the operator
made a statement about in the last ``questions.recent_statement_s``); the drone flies it while the
per-second filter fuses its sensor readings, and whatever the human does meanwhile (answers,
volunteered statements, new sketches) is fused the second it happens. A new sketch gives a new
codebook and model version at once; the planner sees its questions from the next decision on.
The next decision is planned when the action has ended, from the belief its observation
updated; or, with the planner "predictive" (the live console's), while the action executes, for
each likely observation (:mod:`harps.core.planning.decision_maker`), and the robot acts at once from
the plan for the observation that came. Capture or the flight-time limit ends the trial.

The session does no I/O and knows no UI: :meth:`Session.step` advances one simulated second and
returns the events of that second (:mod:`harps.core.mission.events`), which the recorder logs
and the console draws. Batch trials call it as fast as the CPU allows; the console paces it with
a clock and feeds the operator's input through :meth:`Session.submit_sketch`,
:meth:`Session.submit_statement` and :meth:`Session.submit_answer`. The mode decides what the
human may do (:mod:`harps.core.mission.modes`).

The parts: :class:`~harps.core.mission.decisions.Decisions` (plans), a
:class:`~harps.core.mission.flight_cursor.FlightCursor` (the flight under way), a
:class:`~harps.core.mission.asking.QuestionDesk` (the question's life),
a :class:`~harps.core.mission.belief_tracker.BeliefTracker` (the belief and its reports) and a
:class:`Tally` (the counts the summary reports).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

from harps.core.domain.codebook import Codebook, Sketch, make_sketch, reference_outline, relation_truth
from harps.core.domain.dynamics import MODE_NAMES, ROAD
from harps.core.domain.geometry import bearing_deg
from harps.core.domain.model import ROLLOUT_POLICIES, HarpsModel, observation
from harps.core.domain.scenario import Scenario
from harps.core.domain.sensors import NO, NULL, YES, ZONE_DETECTED
from harps.core.domain.statements import Statement
from harps.core.errors import SessionError, SettingError
from harps.core.mission.asking import OUTCOME_CODES, Outcome, PendingQuestion, QuestionDesk, outcome_phrase
from harps.core.mission.belief_tracker import BeliefTracker
from harps.core.mission.decisions import Anytime, Decisions, decision_event
from harps.core.mission.events import (
    AnswerGiven,
    DroneState,
    Event,
    QuestionAsked,
    SketchAdded,
    SketchRetired,
    StatementMade,
    TrialEnded,
    TrialStarted,
    Truth,
)
from harps.core.mission.flight_cursor import FlightCursor
from harps.core.mission.modes import MODES, NOBODY, Mode
from harps.core.mission.policies import POLICIES, PolicyName, make_baseline
from harps.core.planning.decision_maker import (
    HARPS_SEARCH,
    TIE_BREAKS,
    CloseSearch,
    DecisionMaker,
    PlannerKind,
    TieBreakName,
)
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import PlannerConfig
from harps.core.pomdp.seeding import spawn_streams
from harps.core.sim.human import SimulatedHuman, SimulatedHumanConfig
from harps.core.sim.world import World, WorldStreams


@dataclass(frozen=True)
class SessionConfig:
    """How a trial is run: who may do what and how the robot plans."""

    mode: Mode = "both"
    """robot, active, passive or both (see :mod:`harps.core.mission.modes`)."""
    human: Literal["sim", "none", "operator"] = "sim"
    """Who the human is: the simulated operator, nobody, or a person at the console."""
    planner: PlannerKind = "replan"
    """Plan the next decision once the action has ended, from the updated belief ("replan"); or
    during the action, per possible observation ("predictive", the paper's and the live console's,
    which plans for as long as the action flies) or on the dynamics alone ("blind"). See
    :data:`~harps.core.planning.decision_maker.PlannerKind`. "replan" is the default because it gives
    every decision the whole budget, and captured more in less time (decision record 001)."""
    policy: PolicyName = "pomcp"
    """Who decides: the POMCP planner, or a baseline (random, heuristic, clairvoyant; see
    :mod:`harps.core.mission.policies`). Baselines ask no questions."""
    search: PlannerConfig = HARPS_SEARCH
    """How each search runs: simulations per decision, depth, exploration, backup, action selection."""
    rollout: Literal["greedy", "random"] = "greedy"
    """Rollout policy: fly at the simulated target (mostly), or random moves; why greedy: decision
    record 003."""
    close_search: CloseSearch | None = field(default_factory=CloseSearch)
    """How the robot searches once its belief is concentrated (spread at most ``close_search.spread_m``):
    a tree ``tree_depth`` actions deep with ``budget_factor`` times the budget (see
    :class:`~harps.core.planning.decision_maker.CloseSearch`); None keeps ``search`` throughout."""
    default_move: Literal["none", "heuristic"] = "none"
    """A move each search keeps unless it finds a better one by ``search.default_z`` paired
    standard errors: "heuristic", toward the belief's densest place. Off by default: it makes two
    searches agree only by keeping the default, and it cost captures (decision record 006). It needs
    ``tie_break="none"``."""
    tie_break: TieBreakName = "sighting"
    """How a search chooses among the moves its paired returns cannot tell from the best (within
    ``search.default_z`` standard errors): "none", by its own noise (the highest mean); "sighting",
    the move whose flight would see the belief's target most
    (:func:`~harps.core.planning.tie_breaks.sighting_preference`); "centroid", the move ending nearest
    the belief's mean (:func:`~harps.core.planning.tie_breaks.centroid_preference`). Not with
    ``default_move``; why sighting: decision record 007."""
    particles: int = 10_000
    """Belief particles (decision record 004)."""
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
        if self.policy not in POLICIES:
            raise SettingError(f"policy must be one of {', '.join(POLICIES)}, got {self.policy!r}")
        if self.rollout not in ROLLOUT_POLICIES:
            raise SettingError(f"rollout must be one of {', '.join(ROLLOUT_POLICIES)}, got {self.rollout!r}")
        if self.close_search is not None and not isinstance(self.close_search, CloseSearch):
            raise SettingError(f"close_search must be a CloseSearch or None, got {self.close_search!r}")
        if self.default_move not in ("none", "heuristic"):
            raise SettingError(f"default_move must be none or heuristic, got {self.default_move!r}")
        if self.tie_break not in TIE_BREAKS:
            raise SettingError(f"tie_break must be one of {', '.join(TIE_BREAKS)}, got {self.tie_break!r}")
        if self.tie_break != "none" and self.default_move != "none":
            raise SettingError(
                f"give a default_move or a tie_break, not both (tie_break is {self.tie_break!r}):"
                " set tie_break='none' with a default_move"
            )
        if (self.tie_break != "none" or self.default_move != "none") and not self.search.root_sweep:
            raise SettingError(
                "default_move and tie_break compare the moves on a root sweep's paired returns:"
                " set search.root_sweep (the default) or leave them off"
            )
        if self.search.simulations is None:
            raise SettingError("a mission counts its planning budget in simulations: set search.simulations")
        if self.particles < 1 or self.grid_cells < 1:
            raise SettingError("particles and grid_cells must be at least 1")

    @property
    def simulations(self) -> int:
        """Simulations per decision."""
        return int(self.search.simulations or 0)

    def with_budget(self, simulations: int | None = None, particles: int | None = None) -> SessionConfig:
        """This configuration with another simulation budget and/or particle count (None keeps it)."""
        search = self.search if simulations is None else replace(self.search, simulations=int(simulations))
        return replace(self, search=search, particles=self.particles if particles is None else int(particles))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready configuration for the log's metadata."""
        return asdict(self)


@dataclass
class Tally:
    """What a trial has done so far (the summary's and the end event's counts)."""

    decisions: int = 0
    questions: int = 0
    answers: int = 0
    """Questions answered Yes or No (Null is no answer)."""
    statements: int = 0
    sketches: int = 0


class Session:
    """One trial: the true world, the simulated or real human, the filter and the planner."""

    def __init__(
        self,
        scenario: Scenario,
        config: SessionConfig | None = None,
        seed: int = 0,
        anytime: Anytime | None = None,
        standby: Callable[[], bool] | None = None,
        cancel: threading.Event | None = None,
    ) -> None:
        """``anytime``: plan ahead in wall-clock time (the live console; see
        :class:`~harps.core.mission.decisions.Anytime`); None keeps to the simulation budget.
        ``standby``: while it returns True the planner is not ready and the belief heuristic
        decides (the live console's first start, see :mod:`harps.core.mission.warmup`).
        ``cancel``: set it when the trial is to be stopped (a signal); a search under way then ends
        after its current batch rather than its budget, and the caller ends the trial with :meth:`stop`."""
        self.scenario = scenario
        self.config = c = config or SessionConfig()
        self.seed = int(seed)
        self.streams = spawn_streams(self.seed)
        allowed = NOBODY if c.human == "none" else MODES[c.mode]
        self.may_sketch, self.asks, self.tells = allowed
        self.world = World(scenario, WorldStreams.of(self.streams))
        self.human = (
            SimulatedHuman(scenario, c.human_model, self.streams["human"])
            if c.human == "sim" and any(allowed)
            else None
        )
        self.codebook = Codebook()
        self.model = HarpsModel(scenario, self.codebook, questions_enabled=self.asks, start_node=self.world.start_node)
        belief = ParticleBelief.from_model(self.model, c.particles, self.streams["filter"])
        self.tracker = BeliefTracker(belief, self.streams["filter"], scenario.area, c.grid_cells)
        maker = DecisionMaker(
            c.search,
            kind=c.planner,
            min_branch_probability=c.min_branch_probability,
            rollout=ROLLOUT_POLICIES[c.rollout],
            default=None if c.default_move == "none" else c.default_move,
            close=c.close_search,
            tie_break=None if c.tie_break == "none" else c.tie_break,
        )
        baseline = None if c.policy == "pomcp" else make_baseline(c.policy, self.streams["planner"], self.world)
        self.planning = Decisions(maker, self.streams["planner"], baseline, anytime, standby, cancel)
        self.desk = QuestionDesk(scenario.questions.answer_window_s)
        self._last_question: tuple[str, float, Outcome] | None = None
        self._stated: dict[str | None, float] = {}
        """When the operator last made a statement about each label (casefolded; None: the mode)."""
        self.tally = Tally()
        self._cursor: FlightCursor | None = None
        self._started = False
        self.ended: TrialEnded | None = None
        self.first_sighting_s: float | None = None
        """The first simulated time the true target was in the sensor's view (detected or captured),
        whatever the noisy reading said; None while it never was. It splits a trial's misses into a
        search that never found the target and an interception that failed after it did."""

    # -- state -----------------------------------------------------------------------------

    @property
    def belief(self) -> ParticleBelief:
        """The robot's belief now."""
        return self.tracker.belief

    @property
    def time(self) -> float:
        """Simulated seconds since the start: the last second stepped through.

        (The world computes a whole flight when it starts, so its own clock runs ahead during one.)
        """
        return self._cursor.time if self._cursor is not None else self.world.time

    @property
    def action_end(self) -> float | None:
        """Simulated second at which the action under way ends; None between actions."""
        return None if self._cursor is None else self._cursor.end_t

    @property
    def finished(self) -> bool:
        """True once the trial has ended."""
        return self.ended is not None

    @property
    def pending_question(self) -> tuple[int, str, float] | None:
        """(question id, text, asked at) of the question awaiting an answer, or None."""
        p = self.desk.pending
        return None if p is None else (p.question_id, p.text, p.asked_t)

    @property
    def question_expires(self) -> float | None:
        """Simulated second at which the open question's window closes (None when none is open)."""
        p = self.desk.pending
        return None if p is None else p.expires_t

    @property
    def withheld_questions(self) -> frozenset[int]:
        """Question ids the robot would not ask now (see :meth:`_withheld`)."""
        return self._withheld(self.time)

    def _withheld(self, t: float) -> frozenset[int]:
        """Question ids not to offer at ``t``: those about a label the operator (a person or the
        simulated one) made a statement about less than ``questions.recent_statement_s`` simulated
        seconds before, and the mode question after a statement about the mode. The robot does not
        ask what it has just been told."""
        window = self.scenario.questions.recent_statement_s
        out: set[int] = set()
        for label, stated_t in self._stated.items():
            if t - stated_t < window:
                out.update([0] if label is None else self.codebook.relation_question_ids(label))
        return frozenset(out)

    def question_truth(self, question_id: int) -> float:
        """The relation model of question ``question_id`` at the true target now (what a perfectly
        informed operator would go by: above 0.5 means "yes"). For scripted operators and tests."""
        return self._truth(question_id)

    def _target_now(self) -> tuple[float, float, int]:
        """The true target at the current second of the flight (or the world's state between flights)."""
        seen = None if self._cursor is None else self._cursor.target()
        return seen if seen is not None else self.world.target

    def _truth(self, question: int) -> float:
        x, y, mode = self._target_now()
        # The model packs the codebook it was built with, which is always the current one.
        return float(relation_truth(self.model.params.semantic, int(question), x, y, float(mode)))

    def _label_truths(self, label: str) -> list[float]:
        return [self._truth(q) for q in self.codebook.relation_question_ids(label)]

    # -- the loop ----------------------------------------------------------------------------

    def start(self) -> list[Event]:
        """The trial's first events (call once; :meth:`step` calls it if needed)."""
        if self._started:
            return []
        self._started = True
        c = self.config
        return [
            TrialStarted(
                0.0, c.mode, c.planner, self.seed, self.scenario.name, c.human, self.world.start_node, c.policy
            ),
            self.tracker.summary(0.0, "start", None),
        ]

    def step(self) -> list[Event]:
        """Advance one simulated second; the events it produced (none once the trial is over)."""
        events = self.start()
        if self.finished:
            return events
        if self._cursor is None:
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
        events: list[Event] = []
        if self.desk.pending is not None:  # the open question ends with the trial: every asking gets its end
            events.extend(self._take_answer(self.desk.due(self.time) or "closed_by_stop", self.time))
        return [*events, self._end("stopped", self.time)]

    def summary(self) -> dict[str, Any]:
        """The trial's figures (the contract of ``harps sim --json``)."""
        e, n = self.ended, self.tally
        return {
            "captured": bool(e.captured) if e else False,
            "time_to_capture_s": e.time_to_capture_s if e else None,
            "first_sighting_s": self.first_sighting_s,
            "reason": e.reason if e else None,
            "duration_s": e.t if e else self.time,
            "decisions": n.decisions,
            "questions": n.questions,
            "answers": n.answers,
            "statements": n.statements,
            "sketches": n.sketches,
            "seed": self.seed,
            "mode": self.config.mode,
            "human": self.config.human,
            "planner": self.config.planner,
            "policy": self.config.policy,
        }

    # -- decisions ---------------------------------------------------------------------------

    def _decide(self) -> list[Event]:
        t = self.time
        node = self.world.drone_node
        withheld = self._withheld(t)
        plan = self.planning.next_plan(
            self.model, self.belief, self.codebook.version, node, self.desk.pending is None, withheld
        )
        if self.desk.pending is not None and plan.model.parts(plan.action, node).question_id is not None:
            # One question at a time: a forecast made while the question was open may still ask.
            move = plan.model.flight_to(node, plan.model.parts(plan.action, node).destination)
            plan = replace(plan, action=move)
        self.model = plan.model
        events: list[Event] = [
            self.tracker.grid(t),
            decision_event(t, self.tally.decisions, node, plan, self.codebook.version),
        ]
        parts = plan.model.parts(plan.action, node)
        self.desk.start_action()
        if parts.question_id is not None and self.desk.pending is None:
            qid = int(parts.question_id)
            q = self.codebook.questions()[qid]
            text = q.render()
            self.tracker.belief = self.belief.tagged()  # an answer is about the target as of now
            x, y, _ = self._target_now()
            truths = [] if q.label is None else self._label_truths(q.label)
            asked = self.desk.ask(
                t,
                PendingQuestion(
                    qid,
                    text,
                    decision=self.tally.decisions,
                    asked_states=self.belief.states.copy(),  # the belief's own rows move on
                    truth=self._truth(qid),
                    label_truths=truths,
                    target=(x, y),
                ),
            )
            self.tally.questions += 1
            events.append(QuestionAsked(t, qid, text, self.tally.decisions, asked.expires_t))
            if self.human is not None:
                answer, latency = self.human.answer(asked.truth)  # judged on the target as asked
                self.desk.schedule("unavailable" if answer == NULL else "yes" if answer == YES else "no", latency)
        self.tally.decisions += 1
        self._cursor = FlightCursor(self.world.fly_to(parts.destination), t)
        # The next decision, planned while this action flies.
        end_t = self._cursor.end_t
        self.planning.plan_ahead(plan, self.belief, end_t - t, self._withheld(end_t))
        return events

    # -- one second of a flight --------------------------------------------------------------

    def _second(self) -> list[Event]:
        cursor = self._cursor
        assert cursor is not None
        flight = cursor.flight
        second = cursor.next()
        s = second.observed  # the filter gets what the robot observed, never the truth
        belief_event = self.tracker.second(self.model, s, survived=not (s.last and flight.captured))
        if self.first_sighting_s is None and second.zone >= ZONE_DETECTED:
            self.first_sighting_s = s.t
        x, y, hx, hy = s.pose
        left = float(self.scenario.drone.flight_time_s) - s.t
        events: list[Event] = [
            DroneState(s.t, x, y, bearing_deg(hx, hy), flight.speed, flight.destination, s.reading, left),
            Truth(s.t, second.target[0], second.target[1], MODE_NAMES[second.target[2]], second.zone),
            belief_event,
        ]
        if s.last and (flight.captured or flight.timed_out):
            if self.desk.pending is not None:  # the trial ends: a reply due by now counts, else it is cut off
                cut: Outcome = "closed_by_capture" if flight.captured else "closed_by_timeout"
                events.extend(self._take_answer(self.desk.due(s.t) or cut, s.t))
            events.append(self._end("capture" if flight.captured else "timeout", s.t))
            return events
        events.extend(self._human_second(s.t))
        if s.last:
            self.tracker.arrive(self.model, flight.destination)
            self.planning.observed(observation(int(flight.readings.max()), self.desk.answer_code))
            self._cursor = None
        return events

    def _human_second(self, t: float) -> list[Event]:
        """What the simulated human does in this second."""
        events: list[Event] = []
        due = self.desk.due(t)
        if due is not None:
            events.extend(self._take_answer(due, t))
        h = self.human
        if h is None:
            return events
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

    # -- fusing what the human said ----------------------------------------------------------

    def _take_answer(self, outcome: Outcome, t: float) -> list[Event]:
        own = (
            self._cursor is not None
            and self.desk.pending is not None
            and (self.desk.pending.decision == self.tally.decisions - 1)
        )  # the action that asked is still flying: the answer is part of its observation
        p = self.desk.close(outcome, own)
        if OUTCOME_CODES[outcome] != NULL and not own:
            self.planning.belief_changed()  # a plan forecast without this answer is stale
        self._last_question = (p.text, t, outcome)
        q = self.codebook.questions()[p.question_id]
        truth, truths, (x, y) = p.truth, p.label_truths, p.target
        events: list[Event] = [
            AnswerGiven(
                t, p.question_id, p.text, outcome, t - p.asked_t, q.relation, q.label or "", truth, truths, x, y
            )
        ]  # fmt: skip
        answer = OUTCOME_CODES[outcome]
        if answer in (YES, NO):
            self.tally.answers += 1
            # The answer is about the codebook it was asked under (a sketch since then renumbers
            # nothing) and about the target when it was asked.
            events.append(self.tracker.answer(self.model, t, p.question_id, answer, p.asked_states))
        return events

    def _take_statement(self, statement: Statement, t: float, source: str) -> list[Event]:
        qid = self.codebook.question_id(statement.question)
        truths = [] if statement.label is None else self._label_truths(statement.label)
        x, y, _ = self._target_now()
        believed = self.tracker.filter.statement_probability(self.model, self.belief, qid, statement.holds)
        self.tally.statements += 1
        self._stated[None if statement.label is None else statement.label.casefold()] = t
        return [
            StatementMade(
                t,
                statement.render(),
                statement.relation,
                statement.label or "",
                statement.negated,
                statement.hedged,
                source,
                self._truth(qid),
                truths,
                x,
                y,
                believed,
            ),
            self.tracker.statement(self.model, t, qid, statement.holds, statement.hedged),
        ]

    def _take_sketch(self, sketch: Sketch, t: float, source: str) -> list[Event]:
        self.codebook = self.codebook.add(sketch)
        self.model = self.model.with_codebook(self.codebook)
        self.tally.sketches += 1
        return [
            SketchAdded(
                t,
                sketch.label,
                [float(v) for v in sketch.points.ravel()],
                [float(v) for v in sketch.hull.ravel()],
                [float(v) for v in sketch.vertices.ravel()],
                sketch.speed_factor,
                self.codebook.version,
                source,
            )
        ]

    # -- operator input (the console) --------------------------------------------------------

    def submit_sketch(self, sketch: Sketch, source: str = "operator") -> list[Event]:
        """A sketch from ``source``; SessionError when the mode forbids it, SketchError when its label is taken."""
        if not self.may_sketch:
            raise SessionError(f"sketches are not part of {self.config.mode!r} mode")
        return self._take_sketch(sketch, self.time, source)

    def submit_removal(self, label: str) -> list[Event]:
        """The operator removes the sketch ``label`` from the questions; SessionError when the mode
        has no sketches or no questions, SketchError when there is no such sketch."""
        if not self.may_sketch or not self.asks:
            raise SessionError(f"removing a sketch from the questions is not part of {self.config.mode!r} mode")
        self.codebook = self.codebook.retire(label)
        self.model = self.model.with_codebook(self.codebook)
        sketch = self.codebook.find(label)
        assert sketch is not None
        events: list[Event] = [SketchRetired(self.time, sketch.label, self.codebook.version)]
        p = self.desk.pending
        if p is not None and p.question_id in self.codebook.relation_question_ids(sketch.label):
            events.extend(self._take_answer("closed_by_removal", self.time))  # withdrawn with its sketch
        return events

    def submit_statement(self, statement: Statement) -> list[Event]:
        """An operator's statement; SessionError when the mode forbids statements, SketchError when
        it names no sketch of the codebook."""
        if not self.tells:
            raise SessionError(f"statements are not part of {self.config.mode!r} mode")
        events = self._reference(statement.label)
        return events + self._take_statement(statement, self.time, "operator")

    def _reference(self, label: str | None) -> list[Event]:
        """The reference region a statement names, entered into the codebook the first time: a
        camera's view ("cam 3") or a point's disc ("430,210"). Nothing for a sketch's label."""
        if label is None or self.codebook.find(label) is not None:
            return []
        sc = self.scenario
        outline = reference_outline(label, sc.area, sc.cameras)
        if outline is None:
            return []
        points, source = outline
        return self._take_sketch(make_sketch(label, points, sc.sketch, sc.area), self.time, source)

    def submit_answer(self, answer: int) -> list[Event]:
        """The operator's Yes, No or don't know (Null) to the open question; :class:`SessionError`
        when none is open."""
        if self.desk.pending is None:
            last = self._last_question
            if last is None:
                raise SessionError("no question is waiting for an answer")
            text, closed_t, ended = last
            raise SessionError(
                f"no question is waiting for an answer: the last one ({text}) closed"
                f" {max(0.0, self.time - closed_t):.0f} s ago ({outcome_phrase(ended)})"
            )
        if answer not in (YES, NO, NULL):
            raise SessionError("answer yes, no or don't know")
        outcome: Outcome = "yes" if answer == YES else "no" if answer == NO else "dont_know"
        return self._take_answer(outcome, self.time)

    # -- the end -----------------------------------------------------------------------------

    def _end(self, reason: str, t: float) -> TrialEnded:
        self.planning.stop()
        captured = reason == "capture"
        n = self.tally
        self.ended = TrialEnded(
            t, reason, captured, t if captured else None, n.decisions, n.questions, n.answers, n.statements, n.sketches
        )
        return self.ended
