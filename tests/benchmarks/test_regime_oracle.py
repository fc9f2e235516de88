"""The regime oracle: the truth decides exactly where the belief is in the regime asked for."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from benchmarks.regime_oracle import PRESENT_PARTICLES, oracle_session, present_belief
from harps.core.domain.dynamics import TARGET_X, ZONES_CAPTURED, ZONES_NONE
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.errors import SettingError
from harps.core.mission.decisions import Decisions
from harps.core.mission.events import Decision
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import Plan, target_spread
from harps.core.pomdp.belief import ParticleBelief

SMALL = SessionConfig(human="none").with_budget(simulations=40, particles=300)


@pytest.mark.parametrize("regime", ["close", "spread"])
def test_the_clairvoyant_decides_exactly_in_the_regime(regime: str) -> None:
    """Seed 2 with a 300 m border: every decision on a belief in the regime is the clairvoyant's,
    every other one the planner's. With the planner on the spread beliefs both kinds occur; with
    the clairvoyant on them the trial may end before the belief ever concentrates."""
    session = oracle_session(2, regime, 300.0, SMALL)  # type: ignore[arg-type]
    sources: dict[bool, set[str]] = {True: set(), False: set()}
    while not session.finished:
        expected = None
        if session.action_end is None:
            close = target_spread(session.belief) <= 300.0
            expected = close if regime == "close" else not close
        for event in session.step():
            if isinstance(event, Decision):
                assert expected is not None
                sources[expected].add(event.source)
    assert sources[True] == {"clairvoyant"}
    assert sources[False] == {"search"} if regime == "close" else sources[False] <= {"search"}


def test_the_clairvoyant_on_every_spread_belief_finds_the_target() -> None:
    """Deciding wherever the belief is spread, the clairvoyant finds each of seeds 1-3's targets,
    and the planner takes the trial to a capture."""
    for seed in (1, 2, 3):
        session = oracle_session(seed, "spread", 150.0, SMALL)
        session.run()
        assert session.summary()["captured"]


def test_a_present_belief_is_the_true_state_with_the_beliefs_flight_record() -> None:
    """Every row is the world's state now, but for the last flight's sensor zones, which come
    from the belief (the search reads the truth's position, mode, road and goal, nothing more)."""
    session = oracle_session(4, "all", 150.0, SMALL, knows="present")
    for _ in range(3):
        session.step()
    belief = present_belief(session.world, session.belief, 7)
    assert belief.states.shape == (7, session.belief.states.shape[1])
    np.testing.assert_allclose(belief.weights, 1.0 / 7)
    zones = slice(ZONES_NONE, ZONES_CAPTURED + 1)
    truth = session.world.state.copy()
    truth[zones] = session.belief.states[0, zones]
    np.testing.assert_array_equal(belief.states, np.repeat(truth[None, :], 7, axis=0))


def test_knowing_the_present_the_planner_decides_on_the_true_state(monkeypatch: pytest.MonkeyPatch) -> None:
    """With ``knows="present"`` on every belief, the session's own planner makes every decision
    ("search"), each on copies of the target's true state at that moment, and takes seed 1's target."""
    session = oracle_session(1, "all", 150.0, SMALL, knows="present")
    planned: list[tuple[np.ndarray, np.ndarray]] = []
    original = Decisions.next_plan

    def recording(self: Decisions, model: HarpsModel, belief: ParticleBelief, *args: Any, **kwargs: Any) -> Plan:
        planned.append((belief.states.copy(), session.world.state.copy()))
        return original(self, model, belief, *args, **kwargs)

    monkeypatch.setattr(Decisions, "next_plan", recording)
    sources: set[str] = set()
    while not session.finished:
        sources |= {e.source for e in session.step() if isinstance(e, Decision)}
    assert sources == {"search"}
    assert len(planned) >= 2
    target = slice(TARGET_X, ZONES_NONE)  # position, mode, road, speed and goal
    for states, truth in planned:
        assert len(states) == PRESENT_PARTICLES
        np.testing.assert_array_equal(states[:, target], np.repeat(truth[None, target], len(states), axis=0))
    assert session.summary()["captured"]


def test_knowing_the_present_refuses_a_forecasting_planner() -> None:
    """A predictive plan is made while the action flies, before the truth at the decision is known."""
    with pytest.raises(SettingError, match="replan"):
        oracle_session(1, "all", 150.0, dataclasses.replace(SMALL, planner="predictive"), knows="present")


def test_with_the_operator_and_no_belief_in_the_regime_the_session_plays_as_without_the_oracle() -> None:
    """A border no belief is inside leaves every decision to the session's planner: the trial with
    the simulated operator is the plain session's, second for second (so a run so bordered is the
    control for the oracle's runs with the operator)."""
    config = SessionConfig(human="sim").with_budget(simulations=40, particles=300)
    oracle = oracle_session(3, "close", 1e-9, config)
    plain = Session(load_scenario("default"), config, seed=3)
    oracle.run()
    plain.run()
    # the operator took part, both ways (seed 3: 16 statements and 35 answers)
    assert oracle.summary()["statements"] > 0
    assert oracle.summary()["answers"] > 0
    for key in ("captured", "duration_s", "decisions", "questions", "answers", "statements", "sketches"):
        assert oracle.summary()[key] == plain.summary()[key], key
