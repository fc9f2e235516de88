"""A question's life: open for its window across actions, one at a time, answered about the
target as it was when asked, and how it ended told apart (yes, no, don't know, no answer,
unavailable, or cut off: by the capture, the flight time, a stop, its sketch's removal)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from harps.core.domain import scenario as scenario_module
from harps.core.domain.dynamics import FOOT, MODE, ROAD
from harps.core.domain.model import N_READINGS, HarpsModel
from harps.core.domain.scenario import load_scenario, scenario_from_table
from harps.core.domain.sensors import NO, NULL, YES
from harps.core.domain.target_filter import TargetFilter
from harps.core.errors import ConfigError, SessionError
from harps.core.mission.asking import (
    CLOSED_OUTCOMES,
    OUTCOME_CODES,
    OUTCOMES,
    PendingQuestion,
    QuestionDesk,
    outcome_phrase,
)
from harps.core.mission.events import AnswerGiven, Decision, Event, QuestionAsked, TrialEnded
from harps.core.mission.session import Session, SessionConfig
from harps.core.pomdp.belief import FilterConfig, ParticleBelief, systematic_resample
from harps.core.sim.human import SimulatedHumanConfig

SC = load_scenario("default")
ROAD_QUESTION = 0  # "Is the target on a road?": its truth is the particle's mode


def _run(session: Session) -> list[Event]:
    events: list[Event] = []
    while not session.finished:
        events.extend(session.step())
    return events


def test_the_desk_keeps_a_question_open_for_its_window_and_tells_the_endings_apart() -> None:
    desk = QuestionDesk(15.0)
    desk.ask(10.0, PendingQuestion(3, "Q?"))
    assert desk.pending is not None
    assert desk.pending.expires_t == 25.0
    with pytest.raises(ValueError, match="open already"):
        desk.ask(11.0, PendingQuestion(4, "R?"))
    desk.start_action()  # a new action: the question stays open
    assert desk.due(24.9) is None
    assert desk.pending is not None
    assert desk.due(25.0) == "no_answer"
    desk.close("no_answer", True)
    assert desk.answer_code == NULL
    # a simulated reply arrives after its latency, and only within the window
    desk.ask(30.0, PendingQuestion(3, "Q?"))
    desk.schedule("no", 4.0)
    assert desk.due(33.0) is None
    assert desk.due(34.0) == "no"
    desk.close("no", True)
    assert desk.answer_code == NO
    desk.start_action()
    desk.ask(35.0, PendingQuestion(3, "Q?"))
    desk.close("yes", False)  # it came after its action: no observation carries it
    assert desk.answer_code == NULL
    desk.ask(40.0, PendingQuestion(3, "Q?"))
    desk.schedule("yes", 30.0)  # later than the window: never arrives
    assert desk.due(54.0) is None
    assert desk.due(55.0) == "no_answer"
    desk.close("no_answer", True)
    desk.ask(60.0, PendingQuestion(3, "Q?"))
    desk.schedule("unavailable", 0.0)
    assert desk.due(74.0) is None
    assert desk.due(75.0) == "unavailable"


def test_an_answer_is_judged_where_each_particle_was_when_asked() -> None:
    """Half the particles on a road when asked, then every particle changes mode: a Yes to "on a
    road?" must favour the ones that were on a road then, not the ones on a road now."""
    model = HarpsModel(SC, start_node=0)
    states = model.sample_initial(2000, np.random.default_rng(0))
    states[:1000, MODE], states[1000:, MODE] = ROAD, FOOT
    asked = ParticleBelief.uniform(states).tagged()
    later = asked.states.copy()
    later[:, MODE] = np.where(asked.states[:, MODE] == ROAD, FOOT, ROAD)
    # a resampling in between: ancestors travel with the rows
    moved = systematic_resample(ParticleBelief(later, asked.weights, asked.ancestors), np.random.default_rng(1))
    assert moved.ancestors is not None
    assert np.array_equal(moved.states[:, MODE] == FOOT, moved.ancestors < 1000)
    no_resample = TargetFilter(FilterConfig(resample_threshold=0.0, reinvigorate_fraction=0.0))
    rng = np.random.default_rng(2)
    then, _ = no_resample.fuse_answer(model, moved, ROAD_QUESTION, YES, rng, asked=asked.states)
    now, _ = no_resample.fuse_answer(model, moved, ROAD_QUESTION, YES, rng)
    was_on_road = moved.ancestors < 1000
    assert then.weights[was_on_road].sum() > 0.8  # accuracy 0.9: the road particles of asking time gain
    assert now.weights[was_on_road].sum() < 0.2  # judged where they are now: the opposite
    # particles drawn fresh since asking have no ancestor and are judged where they are
    fresh = ParticleBelief(moved.states, moved.weights, np.full(moved.n, -1))
    judged, _ = no_resample.fuse_answer(model, fresh, ROAD_QUESTION, YES, rng, asked=asked.states)
    np.testing.assert_allclose(judged.weights, now.weights)


def test_one_question_at_a_time_open_across_actions_for_the_window() -> None:
    """Nobody answers: each question stays open for the whole window, through the actions that
    follow, and no other is asked meanwhile; the log says no_answer (or, for one the trial's
    end cut off, how the trial ended)."""
    config = SessionConfig(human="operator").with_budget(simulations=200, particles=2000)
    events = _run(Session(SC, config, seed=5))
    asked = [e for e in events if isinstance(e, QuestionAsked)]
    answers = [e for e in events if isinstance(e, AnswerGiven)]
    decisions = [e for e in events if isinstance(e, Decision)]
    window = SC.questions.answer_window_s
    assert len(asked) >= 3
    assert len(answers) == len(asked)
    for q, a in zip(asked, answers, strict=True):
        assert q.expires_t == q.t + window
        assert a.question_id == q.question_id
        last = a is answers[-1] and events[-1].t < q.expires_t
        # closed in the first flight second at or after the window's end (a flight's last second may be short)
        end = events[-1]
        assert isinstance(end, TrialEnded)
        cut = "closed_by_capture" if end.captured else "closed_by_timeout"
        assert a.answer == (cut if last else "no_answer")
        assert last or q.expires_t <= a.t < q.expires_t + 1.0
    for q, nxt in zip(asked, asked[1:], strict=False):
        assert nxt.t >= q.expires_t  # none asked while one is open
    spanning = [q for q in asked if sum(q.t < d.t < q.expires_t for d in decisions) > 0]
    assert spanning  # some stayed open across a decision (actions shorter than the window)
    with_question = {d.t for d in decisions if d.question_id >= 0}
    assert with_question == {q.t for q in asked}  # a decision logs a question only when it is asked


def test_a_late_answer_arrives_after_its_action_and_is_fused() -> None:
    """A simulated operator slower than the actions: answers come after the action that asked
    (within the window) and are still fused, about the target when asked."""
    human = SimulatedHumanConfig(answer_latency_s=8.0, availability=1.0)
    config = dataclasses.replace(SessionConfig(human="sim", mode="active", human_model=human)).with_budget(
        simulations=200, particles=2000
    )
    events = _run(Session(SC, config, seed=1))
    decisions = [e.t for e in events if isinstance(e, Decision)]
    asked = [e for e in events if isinstance(e, QuestionAsked)]
    answers = [e for e in events if isinstance(e, AnswerGiven)]
    assert len(answers) == len(asked)
    late = [a for a in answers if a.answer in ("yes", "no") and any(a.t - a.latency_s < d < a.t for d in decisions)]
    assert late, "no answer came after the action that asked it"
    for a in answers:
        assert a.answer in ("yes", "no", "no_answer", "closed_by_capture", "closed_by_timeout")
        assert a.latency_s < SC.questions.answer_window_s + 1.0
    for q, a in zip(asked, answers, strict=True):  # one at a time: the n-th answer is to the n-th question
        assert a.question_id == q.question_id
        assert a.t - a.latency_s == pytest.approx(q.t)


def test_the_endings_are_logged_apart_and_only_yes_and_no_are_counted() -> None:
    away = SimulatedHumanConfig(availability=0.0)
    config = SessionConfig(human="sim", mode="active", human_model=away).with_budget(simulations=200, particles=2000)
    session = Session(SC, config, seed=1)
    events = _run(session)
    ends = {e.answer for e in events if isinstance(e, AnswerGiven)}
    assert ends <= {"unavailable", "closed_by_capture", "closed_by_timeout"}  # away: never "no answer in time"
    assert "unavailable" in ends
    assert session.summary()["answers"] == 0
    # the operator's own "don't know" is its own ending
    live = Session(SC, SessionConfig(human="operator").with_budget(simulations=200, particles=2000), seed=4)
    while live.pending_question is None:
        live.step()
    (answer,) = [e for e in live.submit_answer(NULL) if isinstance(e, AnswerGiven)]
    assert answer.answer == "dont_know"
    with pytest.raises(SessionError, match=r"the last one \(Is the target .*\) closed 0 s ago \(don't know\)"):
        live.submit_answer(YES)


@pytest.mark.parametrize("window", [0.5, float("nan"), float("inf")])
def test_a_bad_answer_window_is_refused_by_name(window: float) -> None:
    table = tomllib.loads((Path(scenario_module.__file__).parent / "scenarios" / "default.toml").read_text())
    table["questions"]["answer_window_s"] = window
    with pytest.raises(ConfigError, match="questions.answer_window_s"):
        scenario_from_table(table, "test.toml")


def test_a_stopped_trial_closes_its_open_question() -> None:
    session = Session(SC, SessionConfig(human="operator").with_budget(simulations=200, particles=2000), seed=5)
    while session.pending_question is None:
        session.step()
    events = session.stop()
    assert [type(e).__name__ for e in events] == ["AnswerGiven", "TrialEnded"]
    closed = events[0]
    assert isinstance(closed, AnswerGiven)
    assert closed.answer == "closed_by_stop"
    assert session.pending_question is None


def test_the_cut_off_endings_are_outcomes_of_their_own_said_as_closed_and_fused_as_null() -> None:
    assert set(CLOSED_OUTCOMES) == {"closed_by_capture", "closed_by_timeout", "closed_by_stop", "closed_by_removal"}
    assert set(CLOSED_OUTCOMES) <= set(OUTCOMES)
    assert outcome_phrase("closed_by_capture") == "closed: target captured"
    assert outcome_phrase("closed_by_timeout") == "closed: flight time up"
    assert outcome_phrase("closed_by_stop") == "closed: trial stopped"
    assert outcome_phrase("closed_by_removal") == "closed: sketch removed"
    assert all(OUTCOME_CODES[o] == NULL for o in CLOSED_OUTCOMES)
    desk = QuestionDesk(15.0)
    desk.ask(10.0, PendingQuestion(3, "Q?"))
    desk.close("closed_by_capture", True)
    assert desk.answer_code == NULL
    assert desk.pending is None


@pytest.mark.parametrize(
    ("seed", "flight_time_s", "reason", "outcome"),
    [(6, None, "capture", "closed_by_capture"), (4, 60.0, "timeout", "closed_by_timeout")],
)
def test_the_end_of_the_trial_cuts_an_open_question_off(
    seed: int, flight_time_s: float | None, reason: str, outcome: str
) -> None:
    """Nobody answers and the window outlasts the trial: the question is still open when the trial
    ends, and its end says how (not "no answer in time": its window had not closed)."""
    sc = dataclasses.replace(SC, questions=dataclasses.replace(SC.questions, answer_window_s=10_000.0))
    if flight_time_s is not None:
        sc = dataclasses.replace(sc, drone=dataclasses.replace(sc.drone, flight_time_s=flight_time_s))
    session = Session(sc, SessionConfig(human="operator").with_budget(simulations=100, particles=1000), seed=seed)
    events = _run(session)
    end = events[-1]
    assert isinstance(end, TrialEnded)
    assert end.reason == reason
    asked = [e for e in events if isinstance(e, QuestionAsked)]
    (closed,) = [e for e in events if isinstance(e, AnswerGiven)]
    assert len(asked) == 1
    assert closed.answer == outcome
    assert closed.t == end.t
    assert closed.latency_s == pytest.approx(end.t - asked[0].t)
    assert session.summary()["answers"] == 0


def test_an_answer_after_its_action_joins_no_observation_and_drops_the_forecast() -> None:
    """Slow simulated answers: a Yes or No that comes during a later action (or between two) is
    not part of that action's observation (the model would give it no likelihood), and the next
    decision is searched afresh instead of taken from a forecast made without the answer."""
    human = SimulatedHumanConfig(answer_latency_s=8.0, availability=1.0)
    config = SessionConfig(human="sim", mode="active", planner="predictive", human_model=human).with_budget(
        simulations=200, particles=2000
    )
    session = Session(SC, config, seed=2)
    asked_by: dict[int, int] = {}
    late = 0
    observed: list[tuple[int, int]] = []
    original = session.planning.observed

    def record(observation: int) -> None:
        observed.append((session.tally.decisions - 1, observation))
        original(observation)

    session.planning.observed = record  # type: ignore[method-assign]
    decisions: list[Decision] = []
    while not session.finished:
        events = session.step()
        for e in events:
            if isinstance(e, QuestionAsked):
                asked_by[e.decision] = e.question_id
            if isinstance(e, Decision):
                decisions.append(e)
            if isinstance(e, AnswerGiven) and e.answer in ("yes", "no"):
                asking = max(asked_by)  # one question at a time: the latest asking
                if session.action_end is None or session.tally.decisions - 1 != asking:
                    late += 1
    assert late > 0
    for decision, obs in observed:
        if decision not in asked_by:  # an action that asked nothing carries no answer
            assert obs // N_READINGS == NULL, (decision, obs)
    after_late = [d for d in decisions if d.source == "search"]
    assert after_late  # the stale forecasts were not acted on


def test_removing_a_sketch_withdraws_an_open_question_about_it() -> None:
    from harps.core.domain.codebook import make_sketch

    session = Session(SC, SessionConfig(human="operator").with_budget(simulations=200, particles=2000), seed=5)
    pond = np.array([[905.0, 690.0], [962.0, 690.0], [965.0, 722.0], [910.0, 735.0]])
    session.submit_sketch(make_sketch("Pond", pond, SC.sketch, SC.area))
    while session.pending_question is not None or session.action_end is None:
        session.step()  # into an action with no question open
    qid = session.codebook.relation_question_ids("Pond")[0]
    session.desk.ask(
        session.time, PendingQuestion(qid, "Is the target inside Pond?", decision=session.tally.decisions - 1)
    )
    events = session.submit_removal("Pond")
    ends = [e for e in events if isinstance(e, AnswerGiven)]
    assert len(ends) == 1
    assert ends[0].answer == "closed_by_removal"
    assert session.pending_question is None
