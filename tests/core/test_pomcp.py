"""POMCP mechanics: discounting per duration, depth and leaf values, budgets, cancellation,
deterministic replay, and the typed errors when no decision is possible."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from core.belief import ParticleBelief
from core.pomcp import (
    POMCP, NoLegalActionError, NoSimulationError, PlannerConfig, SearchCancelledError,
)
from core.problems.rocksample import RockSample
from core.problems.tiger import Tiger
from tests.core.toy_models import Chain, constant_leaf


def _belief(model, n: int = 200, seed: int = 0) -> ParticleBelief:
    return ParticleBelief.from_model(model, n, np.random.default_rng(seed))


def test_discount_is_per_unit_of_duration() -> None:
    """Chain of 3 steps of duration 2: the root value is 1 + 0.9**2 + 0.9**4 exactly."""
    chain = Chain(length=3, reward=1.0, duration=2.0, discount=0.9)
    action, info = POMCP(chain, PlannerConfig(simulations=50)).plan(_belief(chain), np.random.default_rng(0))
    assert action == 0
    assert info.values[0] == pytest.approx(1 + 0.9**2 + 0.9**4)
    assert info.visits[0] == 50 and info.simulations == 50


def test_rollouts_stop_at_terminal_states() -> None:
    chain = Chain(length=3)
    _, info = POMCP(chain, PlannerConfig(simulations=100, max_depth=50)).plan(_belief(chain), np.random.default_rng(0))
    assert info.max_depth == 3  # never simulated past the end of the episode
    assert info.model_steps <= 3 * 100


def test_max_depth_and_leaf_value() -> None:
    """Depth 1 on a long chain: value = reward + gamma**duration * leaf estimate (5)."""
    chain = Chain(length=10, reward=1.0, duration=1.0, discount=0.5)
    planner = POMCP(chain, PlannerConfig(simulations=20, max_depth=1), leaf_value=constant_leaf)
    _, info = planner.plan(_belief(chain), np.random.default_rng(0))
    assert info.values[0] == pytest.approx(1 + 0.5 * 5.0)
    assert info.max_depth == 1


def test_simulation_budget_is_exact_and_info_is_consistent() -> None:
    rs = RockSample()
    action, info = POMCP(rs, PlannerConfig(simulations=777, exploration=20)).plan(_belief(rs), np.random.default_rng(1))
    assert info.simulations == 777 and info.stop_reason == "simulations"
    assert info.visits.sum() == 777 and info.visits[action] > 0
    legal = set(rs.legal_actions(rs.sample_initial(1, np.random.default_rng(0))[0]).tolist())
    assert set(np.flatnonzero(info.visits).tolist()) <= legal  # never tries an illegal action
    assert np.isnan(info.values[info.visits == 0]).all() and np.isfinite(info.values[info.visits > 0]).all()
    assert action == int(np.nanargmax(info.values))
    assert 1 <= info.tree_depth <= info.max_depth <= 90 and info.model_steps > info.simulations
    assert info.ranked_actions()[0][0] == action


def test_most_visited_selection() -> None:
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=500, exploration=20, action_selection="visits"))
    action, info = planner.plan(_belief(rs), np.random.default_rng(2))
    assert info.visits[action] == info.visits.max()


def test_same_seed_same_search_and_batching_does_not_matter() -> None:
    """Bit-identical replay: same seed, same tree, whatever the batch size between checks."""
    rs = RockSample()
    belief = _belief(rs, 1000)
    results = []
    for batch_time in (1e-6, 0.005, 10.0):
        planner = POMCP(rs, PlannerConfig(simulations=2000, exploration=20, batch_time_s=batch_time))
        results.append(planner.plan(belief, np.random.default_rng(42)))
    (a0, i0) = results[0]
    for a, info in results[1:]:
        assert a == a0 and info.model_steps == i0.model_steps
        np.testing.assert_array_equal(info.visits, i0.visits)
        np.testing.assert_array_equal(info.values, i0.values)  # bit-identical, not approximately
    other = POMCP(rs, PlannerConfig(simulations=2000, exploration=20)).plan(belief, np.random.default_rng(43))[1]
    assert not np.array_equal(other.values, i0.values, equal_nan=True)


def test_deadline_is_honoured() -> None:
    """A 50 ms deadline with no simulation cap: the search stops on time (overshoot printed)."""
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=None, time_limit_s=0.05, exploration=20))
    planner.warm_up()
    overshoots = []
    for seed in range(5):
        _, info = planner.plan(_belief(rs), np.random.default_rng(seed))
        assert info.stop_reason == "deadline" and info.simulations > 100
        overshoots.append(info.elapsed_s - 0.05)
    print(f"deadline overshoot over 5 searches: max {1e3 * max(overshoots):.2f} ms")
    # generous bound: the driver's batches are ~5 ms; a loaded CI machine may add scheduling delay
    assert max(overshoots) < 0.05


def test_both_budgets_whichever_first() -> None:
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=50, time_limit_s=10.0, exploration=20))
    _, info = planner.plan(_belief(rs), np.random.default_rng(0))
    assert info.simulations == 50 and info.stop_reason == "simulations"


def test_cancel_event_stops_a_search_from_another_thread() -> None:
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=None, time_limit_s=30.0, exploration=20))
    planner.warm_up()
    cancel = threading.Event()
    timer = threading.Timer(0.1, cancel.set)
    timer.start()
    t0 = time.perf_counter()
    action, info = planner.plan(_belief(rs), np.random.default_rng(0), cancel=cancel)
    waited = time.perf_counter() - t0
    timer.join()
    assert info.stop_reason == "cancelled" and info.simulations > 0 and info.visits[action] > 0
    assert waited < 2.0  # far below the 30 s budget: the worker thread ran while the search did


def test_cancel_before_start_raises_typed_error() -> None:
    tiger = Tiger()
    cancel = threading.Event()
    cancel.set()
    with pytest.raises(SearchCancelledError, match="cancelled"):
        POMCP(tiger).plan(_belief(tiger), np.random.default_rng(0), cancel=cancel)


def test_no_legal_action_raises_typed_error() -> None:
    dead = Chain(legal=False)
    with pytest.raises(NoLegalActionError, match="no legal action"):
        POMCP(dead, PlannerConfig(simulations=10)).plan(_belief(dead), np.random.default_rng(0))


def test_tiny_deadline_without_simulations_raises_typed_error() -> None:
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=None, time_limit_s=1e-9))
    with pytest.raises(NoSimulationError, match="before any simulation"):
        planner.plan(_belief(tiger), np.random.default_rng(0))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"simulations": None}, "budget"),
        ({"simulations": 0}, "at least 1"),
        ({"max_depth": 0}, "max_depth"),
        ({"exploration": -1.0}, "exploration"),
        ({"action_selection": "best"}, "action_selection"),
    ],
)
def test_bad_planner_configs_are_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        PlannerConfig(**kwargs)


def test_belief_of_the_wrong_model_is_refused() -> None:
    with pytest.raises(ValueError, match="columns"):
        POMCP(Tiger()).plan(_belief(RockSample()), np.random.default_rng(0))
