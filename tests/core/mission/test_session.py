"""The mission loop: what ends a trial, what each mode lets the human do, sketches mid-trial, replay."""

from __future__ import annotations

import dataclasses
import threading
import time
import tomllib
from pathlib import Path
from typing import TypeVar, cast

import numpy as np
import pytest

from harps.core.domain import scenario as scenario_module
from harps.core.domain.codebook import make_sketch
from harps.core.domain.dynamics import MODE_NAMES
from harps.core.domain.scenario import load_scenario, scenario_from_table
from harps.core.domain.sensors import YES
from harps.core.domain.statements import Statement, parse_statement
from harps.core.errors import ConfigError, SessionError, SketchError
from harps.core.mission.decisions import Anytime
from harps.core.mission.events import (
    AnswerGiven,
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
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import CloseSearch, PlannerKind
from harps.core.sim.human import SimulatedHumanConfig

FAST = {"simulations": 100, "particles": 1000}
BUSY_HUMAN = SimulatedHumanConfig(sketch_interval_s=12.0, statement_interval_s=10.0)

E = TypeVar("E", bound=Event)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("default")


def short(scenario, seconds: float):
    """The scenario with a shorter flight time."""
    return dataclasses.replace(scenario, drone=dataclasses.replace(scenario.drone, flight_time_s=seconds))


def play(scenario, seed: int, **config) -> list[Event]:
    events: list[Event] = []
    Session(scenario, SessionConfig(**config).with_budget(**FAST), seed=seed).run(events.append)
    return events


def of(events: list[Event], kind: type[E]) -> list[E]:
    return [e for e in events if isinstance(e, kind)]


def test_capture_ends_the_trial_at_the_capture_second(scenario) -> None:
    events = play(scenario, 4, human="none")  # a seed the robot alone captures on, quickly
    end = events[-1]
    assert isinstance(events[0], TrialStarted)
    assert isinstance(end, TrialEnded)
    assert end.reason == "capture"
    assert end.captured
    assert end.time_to_capture_s == end.t
    last_truth = of(events, Truth)[-1]
    assert last_truth.t == end.t
    assert last_truth.zone == 2
    assert all(t.zone != 2 for t in of(events, Truth)[:-1])  # and never before: that would have ended it
    assert len(of(events, TrialEnded)) == 1


def test_the_flight_time_limit_ends_the_trial(scenario) -> None:
    events = play(short(scenario, 40.0), 2, human="none")
    end = events[-1]
    assert isinstance(end, TrialEnded)
    assert end.reason == "timeout"
    assert not end.captured
    assert end.time_to_capture_s is None
    assert end.t == pytest.approx(40.0)
    assert max(e.t for e in events) == pytest.approx(40.0)
    drone = of(events, DroneState)
    assert drone[-1].flight_time_left_s == pytest.approx(0.0)
    # The drone reports once a second of flight; a report sooner than a second after the last is a
    # flight's arrival, where the next decision is made, or the end of the flight time.
    decided = [d.t for d in of(events, Decision)]
    assert drone[0].t == pytest.approx(1.0)
    for before, after in zip(drone, drone[1:], strict=False):
        gap = after.t - before.t
        assert 0 < gap <= 1.0 + 1e-9, (before.t, after.t)
        if gap != pytest.approx(1.0):
            assert after.t in decided or after is drone[-1], (before.t, after.t)
    assert drone[-1].t == pytest.approx(end.t)


@pytest.mark.parametrize(
    ("mode", "sketches", "questions", "statements"),
    [
        ("robot", False, False, False),
        ("active", True, True, False),
        ("passive", True, False, True),
        ("both", True, True, True),
    ],
)
def test_modes_restrict_what_the_human_may_do(scenario, mode, sketches, questions, statements) -> None:
    events = play(short(scenario, 150.0), 4, mode=mode, human_model=BUSY_HUMAN)
    assert bool(of(events, SketchAdded)) == sketches
    assert bool(of(events, QuestionAsked)) == questions
    assert bool(of(events, StatementMade)) == statements
    assert all(d.question_id == -1 for d in of(events, Decision)) == (not questions)
    end = cast(TrialEnded, events[-1])  # a trial's events end with its TrialEnded
    assert (end.sketches, end.questions, end.statements) == (
        len(of(events, SketchAdded)),
        len(of(events, QuestionAsked)),
        len(of(events, StatementMade)),
    )
    assert end.answers == sum(a.answer in ("yes", "no") for a in of(events, AnswerGiven))
    assert len(of(events, AnswerGiven)) == len(of(events, QuestionAsked))  # every question gets an answer or a Null


def test_no_human_means_robot_only_whatever_the_mode(scenario) -> None:
    events = play(short(scenario, 100.0), 4, mode="both", human="none", human_model=BUSY_HUMAN)
    assert not of(events, SketchAdded)
    assert not of(events, QuestionAsked)
    assert not of(events, StatementMade)


def test_a_sketch_changes_the_question_set_from_the_next_decision(scenario) -> None:
    events = play(short(scenario, 150.0), 4, mode="active", human_model=BUSY_HUMAN)
    assert len(of(events, SketchAdded)) >= 2
    for i, sketch in enumerate(events):
        if not isinstance(sketch, SketchAdded):
            continue
        before = [e for e in events[:i] if isinstance(e, Decision)]
        after = [e for e in events[i:] if isinstance(e, Decision)]
        if before:
            assert before[-1].codebook_version < sketch.codebook_version
        if after:
            first = after[0]
            assert first.codebook_version >= sketch.codebook_version
            assert first.source == "search"  # the forecast made under the old codebook is void
            n_questions = 1 + 6 * first.codebook_version
            assert all(0 <= q < n_questions for q in first.offered)
    # A question about a sketch is asked only after the sketch exists.
    seen: set[str] = set()
    for e in events:
        if isinstance(e, SketchAdded):
            seen.add(e.label)
        elif isinstance(e, QuestionAsked) and e.question_id > 0:
            assert any(label in e.text for label in seen)


def test_same_seed_same_trial(scenario) -> None:
    def strip(events: list[Event]) -> list[Event]:
        return [dataclasses.replace(e, elapsed_s=0.0) if isinstance(e, Decision) else e for e in events]

    sc = short(scenario, 120.0)
    first, second = play(sc, 7, human_model=BUSY_HUMAN), play(sc, 7, human_model=BUSY_HUMAN)
    assert strip(first) == strip(second)
    assert strip(first) != strip(play(sc, 8, human_model=BUSY_HUMAN))


def test_blind_and_predictive_plans_are_labelled(scenario) -> None:
    sc = short(scenario, 120.0)
    for planner, later in (("predictive", "predicted"), ("blind", "blind")):
        sources = [d.source for d in of(play(sc, 3, planner=planner, human="none"), Decision)]
        assert sources[0] == "search"
        assert later in sources[1:]
        assert set(sources) <= {"search", later}
    # Re-planning plans nothing ahead: every decision is searched once its observation is in.
    replanned = of(play(sc, 3, planner="replan", human="none"), Decision)
    assert len(replanned) > 1
    assert {d.source for d in replanned} == {"search"}


def test_every_update_is_summarised_and_finite(scenario) -> None:
    events = play(short(scenario, 120.0), 5, human_model=BUSY_HUMAN)
    beliefs = of(events, BeliefSummary)
    assert len(beliefs) >= len(of(events, DroneState))
    for b in beliefs:
        assert 0.0 <= b.p_road <= 1.0
        assert 1.0 <= b.ess <= 1000.0 + 1e-6
        assert b.spread_m >= 0.0


def test_operator_input_is_checked_against_the_mode(scenario) -> None:
    robot = Session(scenario, SessionConfig(mode="robot", human="operator").with_budget(**FAST), seed=1)
    robot.step()
    pond = make_sketch("Pond", scenario.region("Pond").polygon, scenario.sketch, scenario.area)
    with pytest.raises(SessionError, match="not part of 'robot' mode"):
        robot.submit_sketch(pond)
    with pytest.raises(SessionError, match="not part of 'robot' mode"):
        robot.submit_statement(Statement("road", None))
    with pytest.raises(SessionError, match="no question is waiting"):
        robot.submit_answer(YES)
    both = Session(scenario, SessionConfig(mode="both", human="operator").with_budget(**FAST), seed=1)
    both.step()
    events = both.submit_sketch(pond)
    assert isinstance(events[0], SketchAdded)
    assert events[0].source == "operator"
    assert both.codebook.labels == ("Pond",)
    with pytest.raises(SketchError, match="exists already"):
        both.submit_sketch(pond)
    told = both.submit_statement(Statement("inside", "Pond", negated=True))
    assert isinstance(told[0], StatementMade)
    assert told[0].source == "operator"
    assert isinstance(told[1], BeliefSummary)


def test_the_session_clock_is_the_last_second_stepped(scenario) -> None:
    session = Session(scenario, SessionConfig(human="none").with_budget(**FAST), seed=3)
    for _ in range(5):
        events = session.step()
        assert session.time == of(events, DroneState)[-1].t
    assert session.time == pytest.approx(5.0, abs=1.0)


def test_the_target_path_of_a_seed_does_not_depend_on_what_the_robot_does(scenario) -> None:
    """Paired arms meet the same target: its path comes from its own stream, second by second.
    (Two policies: the planner and a random walk.)"""
    a = Session(scenario, SessionConfig(human="none").with_budget(**FAST), seed=11)
    b = Session(scenario, SessionConfig(human="none", policy="random"), seed=11)
    ea: list[Event] = []
    eb: list[Event] = []
    a.run(ea.append)
    b.run(eb.append)
    assert [d.destination for d in of(ea, Decision)] != [d.destination for d in of(eb, Decision)]  # flew apart
    assert a.world.start_node == b.world.start_node
    np.testing.assert_array_equal(a.world.path, b.world.path)
    for events, other in ((ea, b.world), (eb, a.world)):  # every truth one logged is on the other's path
        truths = of(events, Truth)
        assert len(truths) > 20
        for truth in truths:
            x, y, mode = other.target_at(truth.t)
            assert (x, y) == pytest.approx((truth.target_x, truth.target_y), abs=1e-9)
            assert MODE_NAMES[mode] == truth.mode


def _anytime_trial(
    scenario, anytime: Anytime, seed: int = 4, wall_s_per_step: float = 0.0
) -> tuple[list[Event], Session]:
    """A 60 s trial; ``wall_s_per_step`` paces it as the console's clock does (the forecast
    thread plans while the session waits)."""
    session = Session(
        short(scenario, 60.0),
        SessionConfig(human="none", planner="predictive").with_budget(**FAST),
        seed=seed,
        anytime=anytime,
    )
    events: list[Event] = []
    while not session.finished:
        events += session.step()
        time.sleep(wall_s_per_step)
    return events, session


def test_anytime_planning_searches_past_the_budget_for_the_actions_wall_time(scenario) -> None:
    """0.05 wall seconds per simulated second: a 5 s action gives its forecast 0.25 s, far more
    than 100 simulations take; every search keeps the budget as its floor, and no planning thread
    outlives the trial."""
    events, session = _anytime_trial(scenario, Anytime(lambda: 0.05, margin_s=0.0), wall_s_per_step=0.05)
    predicted = [d for d in of(events, Decision) if d.source == "predicted"]
    assert predicted
    assert max(d.simulations for d in predicted) > 10 * FAST["simulations"]
    forecasts = session.planning.searches[1:]  # the first is the plan made at the start
    assert all(s.simulations >= FAST["simulations"] * 0.5 for s in forecasts)
    assert not [t for t in threading.enumerate() if t.name == "harps-plan-ahead"]


def test_anytime_planning_obeys_its_cap_and_stops_at_its_floor_when_the_action_ends(scenario) -> None:
    capped, _ = _anytime_trial(scenario, Anytime(lambda: 0.05, margin_s=0.0, cap=150))
    decisions = of(capped, Decision)
    # The close search (a tree deeper than one action) scales the cap with its budget.
    assert all(d.simulations <= 150 for d in decisions if d.tree_depth <= 1)
    assert all(d.simulations <= 150 * CloseSearch().budget_factor for d in decisions)
    # An hour of wall time per simulated second: each forecast runs until the action ends, then
    # stops at its floor; the trial is not held up for its allowance.
    events, session = _anytime_trial(scenario, Anytime(lambda: 3600.0))
    assert isinstance(events[-1], TrialEnded)
    assert len(session.planning.searches) > 2
    assert max(s.seconds for s in session.planning.searches) < 60.0


def test_an_error_in_the_planning_thread_reaches_the_session(scenario, monkeypatch) -> None:
    config = SessionConfig(human="none", planner="predictive").with_budget(**FAST)
    session = Session(scenario, config, seed=1, anytime=Anytime(lambda: 0.01))

    def broken(*args, **kwargs):
        raise RuntimeError("planner bug")

    monkeypatch.setattr(session.planning.maker, "forecast", broken)

    def step_200_times() -> None:
        for _ in range(200):
            session.step()

    with pytest.raises(RuntimeError, match="planner bug"):
        step_200_times()


@pytest.mark.parametrize("planner", ["replan", "predictive"])
def test_a_stop_ends_a_search_of_any_budget_at_once(scenario, planner: PlannerKind) -> None:
    """A signal sets the session's cancel: the decision under way ends after its current batch,
    not after a budget that would take minutes (ten million simulations; without the cancel this
    step would run them all), and the trial can then be stopped."""
    cancel = threading.Event()
    config = SessionConfig(human="none", planner=planner).with_budget(simulations=10_000_000, particles=1000)
    session = Session(scenario, config, seed=4, cancel=cancel)
    cancel.set()
    decision = next(e for e in session.step() if isinstance(e, Decision))
    assert 1 <= decision.simulations < 100_000
    assert session.planning.searches[-1].simulations < 100_000  # the forecast (predictive) too
    assert [type(e) for e in session.stop()][-1] is TrialEnded
    assert session.summary()["reason"] == "stopped"


def test_without_a_stop_the_budget_is_spent(scenario) -> None:
    session = Session(scenario, SessionConfig(human="none").with_budget(simulations=300, particles=1000), seed=4)
    decision = next(e for e in session.step() if isinstance(e, Decision))
    assert decision.simulations == 300


def _recent(scenario, seconds: float):
    """The scenario with another ``questions.recent_statement_s``."""
    return dataclasses.replace(scenario, questions=dataclasses.replace(scenario.questions, recent_statement_s=seconds))


def _asked_about_what_was_just_said(session: Session, events: list[Event], window: float) -> tuple[int, int]:
    """(decisions within ``window`` seconds after a statement, those that offered or asked a
    question about its label, or the mode question after a mode statement)."""
    said = of(events, StatementMade)
    near = bad = 0
    for d in of(events, Decision):
        for s in said:
            if 0.0 <= d.t - s.t < window:
                ids = {0} if s.relation == "road" else set(session.codebook.relation_question_ids(s.label))
                near += 1
                bad += bool(ids & {*d.offered, d.question_id})
    return near, bad


def test_the_robot_asks_nothing_about_what_the_operator_just_said(scenario) -> None:
    """At the console: "seen by cam 2", and the robot does not ask about cam 2 for
    ``questions.recent_statement_s``; with the rule off it asks "Is the target inside cam 2?"
    seconds later (seed 3), which is what the rule is for."""
    window = scenario.questions.recent_statement_s
    assert window == 30.0

    def tell(sc) -> tuple[Session, float, set[int], list[Event]]:
        session = Session(sc, SessionConfig(human="operator").with_budget(**FAST), seed=3)
        while session.time < 3.0:
            session.step()
        events = session.submit_statement(parse_statement("Target is seen by cam 2", session.codebook.labels))
        told_t = session.time
        cam = set(session.codebook.relation_question_ids("cam 2"))
        while session.time < told_t + window + 15.0 and not session.finished:
            events.extend(session.step())
        return session, told_t, cam, events

    session, told_t, cam, events = tell(scenario)
    assert of(events, StatementMade)[0].source == "operator"
    soon = [d for d in of(events, Decision) if d.t - told_t < window]
    later = [d for d in of(events, Decision) if d.t - told_t >= window and d.offered]
    assert soon
    assert all(not cam & {*d.offered, d.question_id} for d in soon)
    assert later
    assert any(cam & set(d.offered) for d in later)  # the rule lapses: cam 2 may be asked about again
    assert session.withheld_questions == frozenset()
    off, off_t, _, off_events = tell(_recent(scenario, 0.0))
    assert any(q.question_id in cam and q.t - off_t < window for q in of(off_events, QuestionAsked))
    assert off.withheld_questions == frozenset()


def test_the_rule_reads_the_time_of_every_statement_and_lapses(scenario) -> None:
    session = Session(scenario, SessionConfig(human="operator").with_budget(**FAST), seed=1)
    session.step()
    pond = make_sketch("Pond", scenario.region("Pond").polygon, scenario.sketch, scenario.area)
    session.submit_sketch(pond)
    assert session.withheld_questions == frozenset()
    session.submit_statement(Statement("north", "pond"))  # any case names the sketch
    session.submit_statement(Statement("road", None, negated=True))
    told_t = session.time
    assert session.withheld_questions == {0, *session.codebook.relation_question_ids("Pond")}
    while session.time < told_t + scenario.questions.recent_statement_s:
        session.step()
    assert session.withheld_questions == frozenset()


@pytest.mark.parametrize("planner", ["replan", "predictive"])
def test_nor_about_what_the_simulated_operator_just_said(scenario, planner: PlannerKind) -> None:
    """The simulated operator's statements count as the console's do, whether the decision is
    searched when the action ends or taken from a forecast made before the statement came."""
    config = SessionConfig(human_model=BUSY_HUMAN, planner=planner).with_budget(**FAST)
    window = scenario.questions.recent_statement_s
    runs = {}
    for seconds in (window, 0.0):
        session = Session(_recent(short(scenario, 150.0), seconds), config, seed=4)
        events: list[Event] = []
        session.run(events.append)
        assert {s.source for s in of(events, StatementMade)} == {"sim"}
        runs[seconds] = _asked_about_what_was_just_said(session, events, window)
    near, bad = runs[window]
    assert near > 10
    assert bad == 0
    assert runs[0.0][1] > 0  # without the rule it offers what it was just told


@pytest.mark.parametrize("seconds", [-1.0, float("nan"), float("inf")])
def test_a_bad_recent_statement_window_is_refused_by_name(seconds: float) -> None:
    table = tomllib.loads((Path(scenario_module.__file__).parent / "scenarios" / "default.toml").read_text())
    table["questions"]["recent_statement_s"] = seconds
    with pytest.raises(ConfigError, match="questions.recent_statement_s"):
        scenario_from_table(table, "test.toml")
    table["questions"]["recent_statement_s"] = 0.0  # off
    assert scenario_from_table(table, "test.toml").questions.recent_statement_s == 0.0
