"""The close search: a concentrated belief is searched with a deeper tree and a larger budget."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.errors import SettingError
from harps.core.mission.events import BeliefSummary
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import Allowance, CloseSearch, DecisionMaker, harps_search, target_spread
from harps.core.pomdp.belief import ParticleBelief

SC = load_scenario("default")


def beliefs(model: HarpsModel) -> tuple[ParticleBelief, ParticleBelief]:
    """(the prior, spread over the map; its particles within 60 m of the town's centre node)."""
    prior = ParticleBelief.from_model(model, 4000, np.random.default_rng(5))
    centre = model.roads.nodes[5]
    near = np.hypot(prior.states[:, TARGET_X] - centre[0], prior.states[:, TARGET_Y] - centre[1]) <= 60.0
    close = ParticleBelief(np.ascontiguousarray(prior.states[near]), np.full(int(near.sum()), 1.0 / near.sum()))
    return prior, close


def test_a_concentrated_belief_gets_the_deeper_search_and_a_spread_one_the_usual() -> None:
    model = HarpsModel(SC, start_node=29)  # the farmhouse, far from town
    prior, close = beliefs(model)
    assert target_spread(prior) > 150.0 >= 60.0 >= target_spread(close) > 0.0
    assert CloseSearch().applies(close)
    assert not CloseSearch().applies(prior)
    maker = DecisionMaker(harps_search(simulations=200), kind="replan", close=CloseSearch())
    assert maker.close_search_for(close) == CloseSearch()
    assert maker.close_search_for(prior) is None
    wide = maker.plan_now(model, prior, np.random.default_rng(1)).info
    assert wide.simulations == 200
    assert wide.tree_depth == 1
    deep = maker.plan_now(model, close, np.random.default_rng(1)).info
    assert deep.simulations == 600
    assert 2 <= deep.tree_depth <= 3
    again = maker.plan_now(model, prior, np.random.default_rng(1)).info  # back to the usual search
    assert again.simulations == 200
    assert again.tree_depth == 1
    plain = DecisionMaker(harps_search(simulations=200), kind="replan", close=None)
    off = plain.plan_now(model, close, np.random.default_rng(1)).info
    assert off.simulations == 200
    assert off.tree_depth == 1
    assert plain.close_search_for(close) is None


def test_a_copy_searches_alike_with_its_own_planners() -> None:
    model = HarpsModel(SC, start_node=29)
    prior, close = beliefs(model)
    maker = DecisionMaker(harps_search(simulations=150), kind="replan", close=CloseSearch(), tie_break="centroid")
    twin = maker.copy()
    blind = maker.copy(kind="blind")
    assert (twin.kind, blind.kind) == ("replan", "blind")
    for other in (twin, blind):
        assert (other.config, other.close, other.tie_break, other.default) == (
            maker.config, maker.close, "centroid", None,
        )  # fmt: skip
        assert (other.min_branch_probability, other.min_branch_simulations) == (0.02, 50)
    for belief in (prior, close):  # the one-action search and the close search
        mine = maker.plan_now(model, belief, np.random.default_rng(3))
        theirs = twin.plan_now(model, belief, np.random.default_rng(3))
        assert (mine.action, mine.info.simulations) == (theirs.action, theirs.info.simulations)
        assert np.array_equal(mine.info.visits, theirs.info.visits)
    assert twin._planner is not maker._planner
    assert twin._close_planner is not maker._close_planner


def test_the_console_cap_and_floor_scale_alike_while_the_action_flies() -> None:
    """Anytime planning (the live console): a forecast made for a concentrated belief searches at
    least 3x the floor and at most 3x the cap; a configured full tree stays full."""
    model = HarpsModel(SC, start_node=29)
    prior, close = beliefs(model)
    maker = DecisionMaker(harps_search(simulations=100), kind="blind", close=CloseSearch())
    action = model.flight_to(29, int(model.roads.destinations(29)[0]))
    near = maker.forecast(model, close, action, np.random.default_rng(2), Allowance(seconds=0.0, cap=150))
    assert near.plans[None].info.simulations == 300  # the floor, 3 x 100, within the cap 3 x 150
    wide = maker.forecast(model, prior, action, np.random.default_rng(2), Allowance(seconds=0.0, cap=150))
    assert wide.plans[None].info.simulations == 100
    full = DecisionMaker(harps_search(simulations=100, tree_depth=None), kind="replan", close=CloseSearch())
    full.plan_now(model, close, np.random.default_rng(2))
    assert full._close_planner is not None
    assert full._close_planner.config.tree_depth is None


def test_the_threshold_is_the_belief_spread_the_log_shows() -> None:
    session = Session(SC, SessionConfig(human="none").with_budget(simulations=50, particles=2000), seed=4)
    summaries = [e for e in session.step() if isinstance(e, BeliefSummary)]
    assert summaries
    assert summaries[-1].spread_m == pytest.approx(target_spread(session.belief), rel=1e-9)
    assert session.planning.maker.close == CloseSearch()  # on by default
    assert SessionConfig(close_search=None).close_search is None
    with pytest.raises(SettingError, match="close_search"):
        SessionConfig(close_search=True)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("spread_m", 0.0, "spread_m"), ("tree_depth", 0, "tree_depth"), ("budget_factor", 0.5, "budget_factor")],
)
def test_close_search_settings_are_checked(field: str, value: float, message: str) -> None:
    changes: dict[str, Any] = {field: value}
    with pytest.raises(SettingError, match=message):
        CloseSearch(**changes)
