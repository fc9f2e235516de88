"""The sighting rate: how often each move's flight would see the belief's target."""

from __future__ import annotations

import numpy as np
import pytest

from harps.core.domain.dynamics import FOOT, GOAL_X, GOAL_Y, MODE, SPEED, TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import harps_search
from harps.core.planning.sighting import sighting_rates
from harps.core.planning.tie_breaks import sighting_preference
from harps.core.pomdp.belief import ParticleBelief

SC = load_scenario("default")
MODEL = HarpsModel(SC, start_node=20)
MOVES = MODEL.roads.destinations(20)
PRIOR = ParticleBelief.from_model(MODEL, 400, np.random.default_rng(0))


def walkers_at(xy: np.ndarray) -> ParticleBelief:
    """The prior's particles moved to walkers (5 m/s) scattered 15 m about ``xy``."""
    states = PRIOR.states.copy()
    states[:, [TARGET_X, TARGET_Y]] = xy + np.random.default_rng(1).normal(0.0, 15.0, (len(states), 2))
    states[:, MODE] = FOOT
    states[:, [GOAL_X, GOAL_Y]] = states[:, [TARGET_X, TARGET_Y]]
    states[:, SPEED] = 5.0
    return ParticleBelief(states, PRIOR.weights, PRIOR.ancestors)


def rates(belief: ParticleBelief, destinations: np.ndarray = MOVES) -> np.ndarray:
    return sighting_rates(MODEL.motion, MODEL.sensor, SC.drone.flight_time_s, belief, destinations, SC.drone.speed_mean)


@pytest.mark.parametrize("move", [int(m) for m in MOVES])
def test_the_flight_toward_the_belief_s_target_sees_it_most(move: int) -> None:
    """Walkers gathered at one move's destination (72 to 304 m off): that move's flight has them
    in view for longest per second of flight."""
    r = rates(walkers_at(MODEL.roads.nodes[move]))
    assert r.shape == (len(MOVES),)
    assert np.all(r >= 0.0)
    assert int(MOVES[np.argmax(r)]) == move
    assert r.max() > 0.0


def test_the_rates_are_a_function_of_the_belief() -> None:
    """The sample and its stream are fixed by the belief: two calls, or a copy, score alike."""
    belief = walkers_at(MODEL.roads.nodes[int(MOVES[0])])
    copy = ParticleBelief(belief.states.copy(), belief.weights.copy())
    np.testing.assert_array_equal(rates(belief), rates(copy))
    np.testing.assert_array_equal(rates(PRIOR), rates(PRIOR))
    assert rates(PRIOR, MOVES[:0]).shape == (0,)


def test_a_capture_counts_more_than_a_look() -> None:
    """Walkers straight ahead within capture range: the rate exceeds one sighting per second."""
    r = rates(walkers_at(MODEL.roads.nodes[int(MOVES[0])]))  # 72 m off
    assert r[0] > 1.0


def test_the_sighting_preference_ranks_every_action_by_its_move() -> None:
    """One score per action; a move's question variants share it; an empty move slot scores below
    every real move."""
    belief = walkers_at(MODEL.roads.nodes[int(MOVES[2])])
    score = sighting_preference(MODEL, belief, 20)
    assert score.shape == (MODEL.n_actions,)
    assert np.all(np.isfinite(score))
    by_move = score.reshape(-1, MODEL.slots)
    assert np.all(by_move == by_move[:, :1])
    row = MODEL.moves[20]
    np.testing.assert_array_equal(by_move[row >= 0, 0], rates(belief))
    if np.any(row < 0):
        assert by_move[row < 0, 0].max() < by_move[row >= 0, 0].min()


def test_a_sighting_tie_break_with_every_move_tied_flies_where_it_would_see_most() -> None:
    """An unreachable threshold makes every move a tie: each decision of the root sweep is a move
    of the highest sighting rate."""
    config = SessionConfig(human="none", tie_break="sighting", search=harps_search(simulations=300, default_z=1e9))
    session = Session(SC, config, seed=3)
    checked = 0
    while not session.finished and checked < 8:
        if session.action_end is None and session.planning.maker.close_search_for(session.belief) is None:
            node = session.world.drone_node
            plan = session.planning.maker.plan_now(session.model, session.belief, np.random.default_rng(checked))
            score = sighting_preference(session.model, session.belief, node)
            assert score[plan.action] == score.max()
            checked += 1
        session.step()
    assert checked == 8
