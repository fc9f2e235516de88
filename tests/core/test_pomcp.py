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
from core.episode import run_episode
from core.problems.tiger import HEAR_LEFT, HEAR_RIGHT, LISTEN, NOTHING, Tiger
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
    # The driver's batches are ~5 ms, and alone on this machine the overshoot stays under 1 ms
    # (benchmarks/deadline_overshoot.py). The bound is loose because a loaded machine can
    # deschedule the process mid-batch; it still fails at once if the deadline were ignored.
    assert max(overshoots) < 0.25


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


def test_tree_reuse_carries_the_subtree_over() -> None:
    """After advance(a, o) the next search starts from the old child's statistics, exactly."""
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=500))
    belief = _belief(tiger)
    planner.plan(belief, np.random.default_rng(0))
    old = planner._searched
    child = old.child(LISTEN, HEAR_LEFT)
    first = old.v_first_q[child]
    expected_visits = old.q_visits[first : first + 3].copy()
    expected_values = old.q_value[first : first + 3].copy()
    assert planner.advance(LISTEN, HEAR_LEFT)
    copied = planner._kept
    np.testing.assert_array_equal(copied.q_visits[:3], expected_visits)
    np.testing.assert_array_equal(copied.q_value[:3], expected_values)
    assert copied.v_visits[0] == old.v_visits[child] and copied.sizes[0] < old.sizes[0]
    _, info = planner.plan(belief, np.random.default_rng(1))
    assert info.reused_simulations == old.v_visits[child] > 0
    assert info.visits.sum() == expected_visits.sum() + 500


def test_subtree_copy_keeps_every_descendant() -> None:
    """Copying a whole tree from its root reproduces it node for node (ids in BFS order)."""
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=3000, exploration=20))
    planner.plan(_belief(rs), np.random.default_rng(2))
    tree = planner._searched
    copy = tree.subtree(0)
    assert tuple(copy.sizes) == tuple(tree.sizes)
    assert copy.v_visits[: copy.sizes[0]].sum() == tree.v_visits[: tree.sizes[0]].sum()
    assert sorted(copy.q_value[: copy.sizes[1]]) == sorted(tree.q_value[: tree.sizes[1]])


def test_no_reuse_after_unseen_observation_model_change_or_reset() -> None:
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=200))
    belief = _belief(tiger)
    planner.plan(belief, np.random.default_rng(0))
    assert not planner.advance(LISTEN, NOTHING)  # never simulated: nothing to keep
    assert planner.plan(belief, np.random.default_rng(0))[1].reused_simulations == 0
    assert planner.advance(LISTEN, HEAR_RIGHT)
    planner.set_model(Tiger())  # a new model version: statistics of the old one are discarded
    assert planner.plan(belief, np.random.default_rng(0))[1].reused_simulations == 0
    planner.advance(LISTEN, HEAR_RIGHT)
    planner.reset()
    assert planner.plan(belief, np.random.default_rng(0))[1].reused_simulations == 0
    planner.plan(belief, np.random.default_rng(0))
    assert planner.plan(belief, np.random.default_rng(0))[1].reused_simulations == 0  # no advance, no reuse
    fresh = POMCP(tiger, PlannerConfig(simulations=200, reuse_tree=False))
    fresh.plan(belief, np.random.default_rng(0))
    assert not fresh.advance(LISTEN, HEAR_LEFT)


def test_whole_episodes_replay_bit_identically() -> None:
    """Same seed: the same actions, observations, rewards and search figures, to the bit."""
    rs = RockSample()

    def play(seed: int):
        planner = POMCP(rs, PlannerConfig(simulations=300, exploration=20))
        return run_episode(rs, planner, seed=seed, particles=500)

    first, second, other = play(5), play(5), play(6)
    assert first.discounted_return == second.discounted_return
    assert [(d.action, d.observation, d.reward) for d in first.decisions] == [
        (d.action, d.observation, d.reward) for d in second.decisions
    ]
    for a, b in zip(first.decisions, second.decisions):
        np.testing.assert_array_equal(a.info.values, b.info.values)
        assert a.info.model_steps == b.info.model_steps and a.info.reused_simulations == b.info.reused_simulations
    assert [d.action for d in other.decisions] != [d.action for d in first.decisions]
