"""What a session emits: one frozen dataclass per kind of event, each logged on its own topic.

The session (:mod:`harps.core.mission.session`) produces these; the recorder
(:mod:`harps.core.mission.recording`) writes each as a flat JSON message on ``TOPIC``; the
analysis reads them back by the same names. Every event carries ``t``, simulated seconds since
the trial started. Fields are plain numbers, strings, booleans and flat lists so a message
decodes straight into a pandas row. The table of topics and fields is ``docs/topics.md``;
``tests/core/test_recording.py`` keeps it in step.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar


@dataclass(frozen=True)
class Event:
    """Base of every session event."""

    TOPIC: ClassVar[str] = ""
    SCHEMA: ClassVar[str] = ""

    t: float
    """Simulated seconds since the start of the trial."""

    def message(self) -> dict[str, Any]:
        """The event as a flat JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class TrialStarted(Event):
    """The trial begins: who takes part and how the robot plans."""

    TOPIC: ClassVar[str] = "/harps/trial/start"
    SCHEMA: ClassVar[str] = "harps.TrialStart"

    mode: str
    """robot, active, passive or both: what the human may do."""
    planner: str
    """predictive or blind."""
    seed: int
    """The session seed."""
    scenario: str
    """The scenario's display name (its ``name`` key, e.g. "valley"); the metadata's ``scenario``
    is what :func:`harps.core.domain.scenario.load_scenario` takes."""
    human: str
    """"sim", "none" or "operator"."""
    start_node: int
    """The intersection the drone starts at (drawn per trial unless the scenario fixes it)."""
    policy: str
    """Who decides: "pomcp" (the planner) or a baseline: "random", "heuristic", "clairvoyant"."""


@dataclass(frozen=True)
class TrialEnded(Event):
    """The trial is over."""

    TOPIC: ClassVar[str] = "/harps/trial/end"
    SCHEMA: ClassVar[str] = "harps.TrialEnd"

    reason: str
    """"capture", "timeout" or "stopped" (the session was ended early)."""
    captured: bool
    """The target was intercepted."""
    time_to_capture_s: float | None
    """Simulated seconds to the capture; None when not captured."""
    decisions: int
    questions: int
    answers: int
    """Questions answered Yes or No (Null is no answer)."""
    statements: int
    sketches: int


@dataclass(frozen=True)
class DroneState(Event):
    """Every simulated second of a flight: where the drone is and what its sensor read."""

    TOPIC: ClassVar[str] = "/harps/drone"
    SCHEMA: ClassVar[str] = "harps.DroneState"

    x: float
    y: float
    heading_deg: float
    """Compass heading of the flight, degrees clockwise from north."""
    speed: float
    """m/s."""
    destination: int
    """Node being flown to."""
    reading: int
    """The sensor's reading this second: 0 none, 1 detected, 2 captured."""
    flight_time_left_s: float


@dataclass(frozen=True)
class Truth(Event):
    """The true target every simulated second (the robot never sees this)."""

    TOPIC: ClassVar[str] = "/harps/truth"
    SCHEMA: ClassVar[str] = "harps.Truth"

    target_x: float
    target_y: float
    mode: str
    """road, foot or returning."""
    zone: int
    """The true sensor zone this second: 0 none, 1 detected, 2 captured."""


BELIEF_UPDATES = ("start", "second", "answer", "statement", "arrival")
"""What can cause a :class:`BeliefSummary`: the trial's prior, a simulated second of flight, an
answer, a statement, the drone's arrival."""


@dataclass(frozen=True)
class BeliefSummary(Event):
    """The robot's belief about the target after each update."""

    TOPIC: ClassVar[str] = "/harps/belief"
    SCHEMA: ClassVar[str] = "harps.BeliefSummary"

    mean_x: float
    mean_y: float
    cov_xx: float
    cov_xy: float
    cov_yy: float
    spread_m: float
    """sqrt(trace of the position covariance): one number for how unsure the robot is."""
    ess: float
    """Effective sample size after the update (after any resampling: then the particle count)."""
    ess_before: float
    """Effective sample size of the evidence's weights, before any resampling: how much of the
    belief the evidence left standing (equal to ``ess`` for an update without evidence)."""
    p_road: float
    """Probability the target is on a road."""
    update: str
    """What caused it: one of :data:`BELIEF_UPDATES`."""
    reinvigorated: int
    """Particles drawn fresh from the prior because the evidence contradicted all of them."""
    discarded: bool
    """The evidence could not be explained at all and was ignored."""
    collapsed: bool
    """The evidence left only a handful of effective particles; the belief was refreshed with
    fresh particles that fit it (``reinvigorated`` says how many)."""


@dataclass(frozen=True)
class Decision(Event):
    """The robot chose its next action."""

    TOPIC: ClassVar[str] = "/harps/decision"
    SCHEMA: ClassVar[str] = "harps.Decision"

    index: int
    """0 for the first decision."""
    node: int
    """Where the drone stands."""
    destination: int
    question_id: int
    """-1 when the action asks nothing."""
    question: str
    """The question's text, "" when none."""
    source: str
    """How the plan was made: "search" (now), "predicted" (during the last action, for the
    observation that came) or "blind" (during the last action, on the dynamics-only prediction)."""
    simulations: int
    elapsed_s: float
    """Wall-clock seconds of the search(es) behind this decision."""
    tree_depth: int
    value: float
    """Estimated value of the chosen action."""
    top_actions: list[str]
    """The best actions, "description: value (visits)", best first."""
    offered: list[int]
    """Question ids offered to the planner at this decision."""
    codebook_version: int
    forecast_simulations: int
    """Simulations of the whole forecast a predicted or blind plan came from (every observation's
    search, made during the previous action); equal to ``simulations`` for a plan made now, 0 for
    a baseline's."""


@dataclass(frozen=True)
class QuestionAsked(Event):
    """The robot asked the operator a question."""

    TOPIC: ClassVar[str] = "/harps/question"
    SCHEMA: ClassVar[str] = "harps.Question"

    question_id: int
    text: str
    decision: int
    """The decision that asked it."""
    expires_t: float
    """Simulated second at which it stops waiting for an answer (the scenario's answer window)."""


@dataclass(frozen=True)
class AnswerGiven(Event):
    """The operator's answer (or the lack of one) to a question."""

    TOPIC: ClassVar[str] = "/harps/answer"
    SCHEMA: ClassVar[str] = "harps.Answer"

    question_id: int
    text: str
    """The question."""
    answer: str
    """How the question ended (:data:`~harps.core.mission.asking.OUTCOMES`): yes, no, dont_know
    (the operator said so), no_answer (its window closed first), unavailable (the simulated
    operator was not there), or cut off while open: closed_by_capture, closed_by_timeout (the
    trial ended), closed_by_stop (it was stopped), closed_by_removal (its sketch was removed)."""
    latency_s: float
    """Simulated seconds from the question to the answer (or to the end of its window, or to what
    cut it off)."""
    relation: str
    label: str
    """The sketch asked about ("" for the mode question)."""
    truth_probability: float
    """The question's relation model at the true target when it was asked (what the answer is
    about): for the accuracy metrics."""
    label_probabilities: list[float]
    """All six relation models of the sketch (inside, near, north, south, east, west) at the
    true target, for the softmax accuracy's p_max; [] for the mode question."""
    target_x: float
    target_y: float
    """The true target when the question was asked."""


@dataclass(frozen=True)
class StatementMade(Event):
    """A statement the operator volunteered."""

    TOPIC: ClassVar[str] = "/harps/statement"
    SCHEMA: ClassVar[str] = "harps.Statement"

    text: str
    relation: str
    """A relation name, or "road" for a mode statement."""
    label: str
    negated: bool
    hedged: bool
    source: str
    """"sim" (the simulated human) or "operator"."""
    truth_probability: float
    """The relation model at the true target (for "road": 1 on a road, else 0)."""
    label_probabilities: list[float]
    """All six relation models of the sketch at the true target; [] for a mode statement."""
    target_x: float
    target_y: float
    """The true target when the statement was made."""
    belief_probability: float
    """How likely the robot's belief found the statement just before it was fused (a low one
    contradicts what the robot believed)."""


@dataclass(frozen=True)
class SketchAdded(Event):
    """A new sketch entered the codebook."""

    TOPIC: ClassVar[str] = "/harps/sketch"
    SCHEMA: ClassVar[str] = "harps.Sketch"

    label: str
    points: list[float]
    """Raw points as x0, y0, x1, y1, ..."""
    hull: list[float]
    """Convex hull vertices, flat, counter-clockwise."""
    vertices: list[float]
    """Reduced polygon, flat, counter-clockwise."""
    speed_factor: float | None
    """Walking speed factor inside (0 impassable); None when not given."""
    codebook_version: int
    source: str
    """"sim" or "operator"."""


@dataclass(frozen=True)
class SketchRetired(Event):
    """The operator removed a sketch from the questions: the robot asks nothing more about it
    (the sketch stays in the codebook, so statements about it still count)."""

    TOPIC: ClassVar[str] = "/harps/sketch/retired"
    SCHEMA: ClassVar[str] = "harps.SketchRetired"

    label: str
    codebook_version: int
    """The codebook version it made."""


@dataclass(frozen=True)
class BeliefGrid(Event):
    """The belief as a heatmap at each decision: probability per cell, rows from the south edge."""

    TOPIC: ClassVar[str] = "/belief/grid"
    SCHEMA: ClassVar[str] = "foxglove.Grid"

    columns: int
    rows: int
    cell_m: float
    """Cell size in metres (square cells from the map's south-west corner)."""
    values: list[float]
    """rows x columns probabilities, row-major from the south-west cell."""


@dataclass(frozen=True)
class CommandEntered(Event):
    """A line the operator entered at the console, and what the console made of it."""

    TOPIC: ClassVar[str] = "/harps/command"
    SCHEMA: ClassVar[str] = "harps.Command"

    text: str
    """The raw text as typed (or the key's command, e.g. "cam 3" for key 3)."""
    accepted: bool
    """False when the console refused it."""
    reply: str
    """What the console said back: the result, or the error shown."""


@dataclass(frozen=True)
class CameraSwitched(Event):
    """The operator switched the camera view (for the paper's view rate)."""

    TOPIC: ClassVar[str] = "/harps/camera"
    SCHEMA: ClassVar[str] = "harps.Camera"

    camera: int
    """1..N for the scenario's cameras, 0 for the drone's own camera."""
    name: str
    """The camera's display name."""


@dataclass(frozen=True)
class SurveyAnswered(Event):
    """One item of the end-of-trial questionnaires (RTLX workload, MDMT trust)."""

    TOPIC: ClassVar[str] = "/harps/survey"
    SCHEMA: ClassVar[str] = "harps.Survey"

    instrument: str
    """"rtlx" or "mdmt"."""
    scale: str
    """The item's scale: the RTLX dimension, or the MDMT factor ("reliable", "capable")."""
    item: str
    """The item as shown."""
    value: float | None
    """0 to 7; None when the operator chose "not applicable" (MDMT only)."""


EVENT_TYPES: tuple[type[Event], ...] = (
    TrialStarted,
    TrialEnded,
    DroneState,
    Truth,
    BeliefSummary,
    Decision,
    QuestionAsked,
    AnswerGiven,
    StatementMade,
    SketchAdded,
    BeliefGrid,
)
"""Every event a session emits, for the recorder's channel registration and the docs check."""
CONSOLE_EVENT_TYPES: tuple[type[Event], ...] = (CommandEntered, CameraSwitched, SurveyAnswered, SketchRetired)
"""Events only a console session (live or scripted) has; only its logs carry these channels, so
an analysis can tell "no camera topic" (a headless trial) from "no camera switches"."""
ALL_EVENT_TYPES: tuple[type[Event], ...] = EVENT_TYPES + CONSOLE_EVENT_TYPES
"""Every event kind any log may hold (the docs check and the log reader)."""
