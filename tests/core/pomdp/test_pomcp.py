"""POMCP mechanics: discounting per duration, depth and leaf values, budgets, cancellation,
deterministic replay, and the typed errors when no decision is possible."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest

from harps.core.errors import (
    NoLegalActionError,
    NoSimulationError,
    SearchCancelledError,
    SettingError,
)
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.episode import run_episode
from harps.core.pomdp.pomcp import POMCP, PlannerConfig, _Tree, paired_difference, preferred_among_ties
from harps.core.pomdp.problems.rocksample import RockSample
from harps.core.pomdp.problems.tiger import (
    HEAR_LEFT,
    HEAR_RIGHT,
    LISTEN,
    NOTHING,
    Tiger,
)
from tests.support.toy_models import Bandit, Chain, DeadEnd, Fork, constant_leaf


def _belief(model, n: int = 200, seed: int = 0) -> ParticleBelief:
    return ParticleBelief.from_model(model, n, np.random.default_rng(seed))


def test_discount_is_per_unit_of_duration() -> None:
    """Chain of 3 steps of duration 2: the root value is 1 + 0.9**2 + 0.9**4 exactly."""
    chain = Chain(length=3, reward=1.0, duration=2.0, discount=0.9)
    action, info = POMCP(chain, PlannerConfig(simulations=50)).plan(_belief(chain), np.random.default_rng(0))
    assert action == 0
    assert info.values[0] == pytest.approx(1 + 0.9**2 + 0.9**4)
    assert info.visits[0] == 50
    assert info.simulations == 50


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


def test_rollouts_end_in_the_leaf_value() -> None:
    """Depth 3 on a long chain: one tree step, a rollout of two, then the leaf estimate."""
    chain = Chain(length=10, reward=1.0, duration=1.0, discount=0.5)
    planner = POMCP(chain, PlannerConfig(simulations=30, max_depth=3), leaf_value=constant_leaf)
    _, info = planner.plan(_belief(chain), np.random.default_rng(0))
    assert info.values[0] == pytest.approx(1 + 0.5 + 0.25 + 0.125 * 5.0)


def test_max_backup_values_the_best_branch() -> None:
    """Fork: max backups give gamma * 1 (within the first few simulations' share); mean backups less."""
    fork = Fork()
    n = 1000
    values = {}
    for backup in ("mean", "max"):
        planner = POMCP(fork, PlannerConfig(simulations=n, exploration=1.0, backup=backup))
        values[backup] = planner.plan(_belief(fork), np.random.default_rng(0))[1].values[0]
    assert values["max"] == pytest.approx(0.9, abs=3 * 0.9 / n)
    # mean backups average in the ~log(n) explorations of the 0-reward branch: 0.894 here
    assert values["mean"] < values["max"] - 0.003


def test_simulation_budget_is_exact_and_info_is_consistent() -> None:
    rs = RockSample()
    action, info = POMCP(rs, PlannerConfig(simulations=777, exploration=20)).plan(_belief(rs), np.random.default_rng(1))
    assert info.simulations == 777
    assert info.stop_reason == "simulations"
    assert info.visits.sum() == 777
    assert info.visits[action] > 0
    legal = set(rs.legal_actions(rs.sample_initial(1, np.random.default_rng(0))[0]).tolist())
    assert set(np.flatnonzero(info.visits).tolist()) <= legal  # never tries an illegal action
    assert np.isnan(info.values[info.visits == 0]).all()
    assert np.isfinite(info.values[info.visits > 0]).all()
    assert action == int(np.nanargmax(info.values))
    assert 1 <= info.tree_depth <= info.max_depth <= 90
    assert info.model_steps > info.simulations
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
        assert a == a0
        assert info.model_steps == i0.model_steps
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
        assert info.stop_reason == "deadline"
        assert info.simulations > 100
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
    assert info.simulations == 50
    assert info.stop_reason == "simulations"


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
    assert info.stop_reason == "cancelled"
    assert info.simulations > 0
    assert info.visits[action] > 0
    assert waited < 2.0  # far below the 30 s budget: the worker thread ran while the search did


def test_cancel_before_start_raises_typed_error() -> None:
    tiger = Tiger()
    cancel = threading.Event()
    cancel.set()
    with pytest.raises(SearchCancelledError, match="cancelled"):
        POMCP(tiger).plan(_belief(tiger), np.random.default_rng(0), cancel=cancel)


def test_a_floor_of_simulations_outlasts_the_deadline_and_cancel() -> None:
    """An anytime search with a floor: a past deadline or a set cancel event stops it only once the
    floor has run, and the floor is the same search as a fixed budget of that many simulations."""
    rs = RockSample()
    belief = _belief(rs, 1000)
    cancel = threading.Event()
    cancel.set()
    planner = POMCP(rs, PlannerConfig(simulations=None, time_limit_s=1e-9, exploration=20))
    _, late = planner.plan(belief, np.random.default_rng(5), min_simulations=700)
    _, stopped = planner.plan(belief, np.random.default_rng(5), cancel=cancel, min_simulations=700)
    fixed = POMCP(rs, PlannerConfig(simulations=700, exploration=20)).plan(belief, np.random.default_rng(5))[1]
    for info, reason in ((late, "deadline"), (stopped, "cancelled")):
        assert info.simulations == 700
        assert info.stop_reason == reason
        np.testing.assert_array_equal(info.visits, fixed.visits)
    capped = POMCP(rs, PlannerConfig(simulations=300, exploration=20)).plan(
        belief, np.random.default_rng(5), min_simulations=700
    )[1]
    assert capped.simulations == 300
    assert capped.stop_reason == "simulations"
    with pytest.raises(SettingError, match="min_simulations"):
        planner.plan(belief, np.random.default_rng(5), min_simulations=-1)


def test_no_legal_action_raises_typed_error() -> None:
    dead = Chain(legal=False)
    with pytest.raises(NoLegalActionError, match="no legal action"):
        POMCP(dead, PlannerConfig(simulations=10)).plan(_belief(dead), np.random.default_rng(0))


def test_tiny_deadline_without_simulations_raises_typed_error() -> None:
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=None, time_limit_s=1e-9))
    with pytest.raises(NoSimulationError, match="before any simulation"):
        planner.plan(_belief(tiger), np.random.default_rng(0))


def test_bad_budget_overrides_and_actions_are_refused() -> None:
    tiger = Tiger()
    planner = POMCP(tiger)
    with pytest.raises(SettingError, match="at least 1"):
        planner.plan(_belief(tiger), np.random.default_rng(0), simulations=0)
    with pytest.raises(SettingError, match="positive"):
        planner.plan(_belief(tiger), np.random.default_rng(0), time_limit_s=-1.0)
    planner.plan(_belief(tiger), np.random.default_rng(0))
    with pytest.raises(ValueError, match="out of range"):
        planner.advance(3, 0)


def test_model_with_nan_rewards_or_bad_discount_is_refused() -> None:
    broken = Chain(reward=float("nan"))
    planner = POMCP(broken, PlannerConfig(simulations=20))  # refused at the search, not before
    belief = _belief(broken)
    with pytest.raises(ValueError, match="non-finite"):
        planner.plan(belief, np.random.default_rng(0))
    with pytest.raises(SettingError, match="discount"):
        POMCP(Chain(discount=0.0))


def test_reused_statistics_never_choose_an_action_illegal_now() -> None:
    """After advance, a belief of dead ends raises instead of returning an inherited action."""
    dead = DeadEnd(dead_at=1)
    planner = POMCP(dead, PlannerConfig(simulations=50))
    planner.plan(_belief(dead), np.random.default_rng(0))
    assert planner.advance(0, 0)
    stuck = ParticleBelief.uniform(np.ones((10, 1)))  # state 1: no legal action
    with pytest.raises(NoLegalActionError):
        planner.plan(stuck, np.random.default_rng(1))
    planner.plan(_belief(dead), np.random.default_rng(0))
    planner.advance(0, 0)
    with pytest.raises(NoSimulationError):  # inherited statistics alone are no decision
        planner.plan(_belief(dead), np.random.default_rng(0), simulations=None, time_limit_s=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"simulations": None}, "budget"),
        ({"simulations": 0}, "at least 1"),
        ({"max_depth": 0}, "max_depth"),
        ({"exploration": -1.0}, "exploration"),
        ({"action_selection": "best"}, "action_selection"),
    ],
)
def test_bad_planner_configs_are_refused(kwargs, message) -> None:
    with pytest.raises(SettingError, match=message):
        PlannerConfig(**kwargs)


def test_belief_of_the_wrong_model_is_refused() -> None:
    with pytest.raises(ValueError, match="columns"):
        POMCP(Tiger()).plan(_belief(RockSample()), np.random.default_rng(0))


def _last_search(planner: POMCP) -> _Tree:
    tree = planner._searched
    assert tree is not None, "the planner kept no tree"
    return tree


def _kept(planner: POMCP) -> _Tree:
    tree = planner._kept
    assert tree is not None, "advance() kept no subtree"
    return tree


def test_tree_reuse_carries_the_subtree_over() -> None:
    """After advance(a, o) the next search starts from the old child's statistics, exactly."""
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=500))
    belief = _belief(tiger)
    planner.plan(belief, np.random.default_rng(0))
    old = _last_search(planner)
    child = old.child(LISTEN, HEAR_LEFT)
    first = old.v_first_q[child]
    expected_visits = old.q_visits[first : first + 3].copy()
    expected_values = old.q_value[first : first + 3].copy()
    assert planner.advance(LISTEN, HEAR_LEFT)
    copied = _kept(planner)
    np.testing.assert_array_equal(copied.q_visits[:3], expected_visits)
    np.testing.assert_array_equal(copied.q_value[:3], expected_values)
    assert copied.v_visits[0] == old.v_visits[child]
    assert copied.sizes[0] < old.sizes[0]
    _, info = planner.plan(belief, np.random.default_rng(1))
    assert info.reused_simulations == old.v_visits[child] > 0
    assert info.visits.sum() == expected_visits.sum() + 500


def _canonical(tree: _Tree, node: int = 0) -> tuple[int, tuple[Any, ...]]:
    """The subtree below ``node`` as nested tuples: visits, and per action (visits, value, children by obs)."""
    first = int(tree.v_first_q[node])
    actions: tuple[Any, ...] = ()
    if first >= 0:
        rows = []
        for a in range(tree.n_actions):
            q = first + a
            children = []
            child = int(tree.q_child[q])
            while child >= 0:
                children.append((int(tree.v_obs[child]), _canonical(tree, child)))
                child = int(tree.v_sibling[child])
            rows.append((int(tree.q_visits[q]), float(tree.q_value[q]), tuple(children)))
        actions = tuple(rows)
    return (int(tree.v_visits[node]), actions)


def test_subtree_copy_is_the_same_tree_node_for_node() -> None:
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=3000, exploration=20))
    planner.plan(_belief(rs), np.random.default_rng(2))
    tree = _last_search(planner)
    assert _canonical(tree.subtree(0)) == _canonical(tree)
    first = int(tree.v_first_q[0])
    for a in np.flatnonzero(tree.q_visits[first : first + rs.n_actions]):
        child = int(tree.q_child[first + a])
        if child >= 0:
            assert _canonical(tree.subtree(child)) == _canonical(tree, child)


def test_continuing_on_a_copy_or_a_grown_tree_changes_nothing() -> None:
    """The same search continued on the original, on its copy, and from a 2-node tree that must grow."""
    rs = RockSample()
    belief = _belief(rs, 500)
    planner = POMCP(rs, PlannerConfig(simulations=800, exploration=20))
    planner.plan(belief, np.random.default_rng(3))
    original = _last_search(planner)
    results = []
    for kept in (original, original.subtree(0)):
        planner._kept = kept
        results.append(planner.plan(belief, np.random.default_rng(4))[1])
    np.testing.assert_array_equal(results[0].visits, results[1].visits)
    np.testing.assert_array_equal(results[0].values, results[1].values)
    grown = []
    for start in (None, _Tree(rs.n_actions, 2)):
        planner._kept = start
        grown.append(planner.plan(belief, np.random.default_rng(5))[1])
    np.testing.assert_array_equal(grown[0].values, grown[1].values)
    assert grown[0].model_steps == grown[1].model_steps


def test_advancing_twice_follows_the_history() -> None:
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=2000))
    planner.plan(_belief(tiger), np.random.default_rng(0))
    after_left = dict(_canonical(_last_search(planner))[1][LISTEN][2])[HEAR_LEFT]
    grandchild = dict(after_left[1][LISTEN][2])[HEAR_RIGHT]
    assert planner.advance(LISTEN, HEAR_LEFT)
    assert _canonical(_kept(planner)) == after_left
    planner._searched = planner._kept  # advance again without a search in between
    assert planner.advance(LISTEN, HEAR_RIGHT)
    assert _canonical(_kept(planner)) == grandchild
    _, info = planner.plan(_belief(tiger), np.random.default_rng(1), simulations=1)
    assert info.reused_simulations == grandchild[0] > 0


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
    for a, b in zip(first.decisions, second.decisions, strict=False):
        np.testing.assert_array_equal(a.info.values, b.info.values)
        assert a.info.model_steps == b.info.model_steps
        assert a.info.reused_simulations == b.info.reused_simulations
    assert [d.action for d in other.decisions] != [d.action for d in first.decisions]


def test_a_default_action_is_kept_unless_the_sweep_finds_better() -> None:
    """Tied arms: a sweep given a default keeps it; without one it picks by its own noise. An arm
    better by 0.5 (sd 1, about 333 paired samples each, so ~6 standard errors) overrides it."""
    config = PlannerConfig(simulations=1000, root_sweep=True, exploration=1.0, default_z=2.0)
    tied = Bandit((0.0, 0.0, 0.0))
    picks: dict[str, list[int]] = {"default": [], "none": []}
    for seed in range(40):
        for key, default in (("default", 2), ("none", None)):
            action, _ = POMCP(tied, config).plan(_belief(tied), np.random.default_rng(seed), default_action=default)
            picks[key].append(action)
    # a false override needs a 2-standard-error excess on one of two arms: p about 0.045 a search
    assert picks["default"].count(2) >= 34
    assert picks["none"].count(2) <= 24  # about a third by chance (binomial 40, 1/3: sd 3)
    better = Bandit((0.0, 0.5, 0.0))
    for seed in range(10):
        action, info = POMCP(better, config).plan(_belief(better), np.random.default_rng(seed), default_action=2)
        assert action == 1
        assert info.visits.sum() == 1000
    # without a sweep there are no paired samples: the default is ignored
    plain = PlannerConfig(simulations=1000, exploration=1.0)
    assert POMCP(better, plain).plan(_belief(better), np.random.default_rng(0), default_action=2)[0] == 1


def test_a_preference_breaks_the_ties_the_sweep_cannot_resolve() -> None:
    """Of the arms within 2 paired standard errors of the best, the preferred one is chosen: among
    tied arms nearly always (a false exclusion needs a 2-standard-error shortfall, p about 0.03
    an arm), never one 6.5 standard errors worse (0.5 with sd 1 and 333 paired samples)."""
    config = PlannerConfig(simulations=1000, root_sweep=True, exploration=1.0, default_z=2.0)
    tied = Bandit((0.0, 0.0, 0.0))
    prefer_last = np.array([0.0, 1.0, 2.0])
    picks = [
        POMCP(tied, config).plan(_belief(tied), np.random.default_rng(seed), preference=prefer_last)[0]
        for seed in range(40)
    ]
    assert picks.count(2) >= 34
    two_best = Bandit((0.0, 0.5, 0.5))
    prefer_first = np.array([2.0, 1.0, 0.0])
    for seed in range(10):
        rng = np.random.default_rng(seed)
        assert POMCP(two_best, config).plan(_belief(two_best), rng, preference=prefer_first)[0] != 0
    picks = [
        POMCP(two_best, config).plan(_belief(two_best), np.random.default_rng(seed), preference=prefer_last)[0]
        for seed in range(40)
    ]
    assert picks.count(2) >= 34
    # equal preferences leave the choice to the returns
    better = Bandit((0.0, 0.5, 0.0))
    flat = np.zeros(3)
    assert all(
        POMCP(better, config).plan(_belief(better), np.random.default_rng(seed), preference=flat)[0] == 1
        for seed in range(10)
    )


def test_ties_are_found_on_the_rows_both_moves_tried_and_the_preferred_one_wins() -> None:
    """Columns: 0 the best, 1 tied with it on the rows both tried (NaN elsewhere: not legal for
    those particles, or a sweep cut short), 2 clearly worse, 3 tried once, 4 not a candidate."""
    rng = np.random.default_rng(0)
    n = 400
    returns = np.column_stack(
        [
            rng.normal(10.0, 1.0, n),
            rng.normal(10.0, 1.0, n),
            rng.normal(5.0, 1.0, n),
            np.full(n, np.nan),
            rng.normal(20.0, 1.0, n),
        ]
    )
    returns[::3, 1] = np.nan
    returns[0, 3] = 99.0
    scores = np.array([0.0, 1.0, 5.0, 9.0, -np.inf])
    assert preferred_among_ties(returns, scores, 2.0) == 1  # 2 is out of the tie, 3 and 4 never in
    assert preferred_among_ties(returns, np.array([1.0, 1.0, 1.0, 1.0, -np.inf]), 2.0) in (0, 1)
    assert preferred_among_ties(returns, scores, np.inf) == 2  # every tried column a tie
    assert preferred_among_ties(returns[:, [3]], np.zeros(1), 2.0) is None
    mean, se = paired_difference(returns, 0, 1)  # type: ignore[misc]
    both = ~np.isnan(returns[:, 1])
    assert mean == pytest.approx(float((returns[both, 0] - returns[both, 1]).mean()))
    assert se == pytest.approx(float((returns[both, 0] - returns[both, 1]).std(ddof=1)) / np.sqrt(both.sum()))


def test_a_bad_preference_is_refused() -> None:
    config = PlannerConfig(simulations=100, root_sweep=True, exploration=1.0)
    tied = Bandit((0.0, 0.0, 0.0))
    planner = POMCP(tied, config)
    for bad in (np.zeros(2), np.array([0.0, np.nan, 1.0])):
        with pytest.raises(SettingError, match="preference"):
            planner.plan(_belief(tied), np.random.default_rng(0), preference=bad)
    with pytest.raises(SettingError, match="not both"):
        planner.plan(_belief(tied), np.random.default_rng(0), preference=np.zeros(3), default_action=1)


def test_a_sweep_keeps_its_paired_returns_when_asked() -> None:
    """One row per swept particle, one column per arm, each the sampled return: the arms' means
    within 4 standard errors (sd 1, 2000 rows: 0.09) of 0, 0.5 and 0, every row complete."""
    better = Bandit((0.0, 0.5, 0.0))
    sweep = PlannerConfig(simulations=6000, root_sweep=True, exploration=1.0)
    _, info = POMCP(better, sweep).plan(_belief(better), np.random.default_rng(3), paired_returns=True)
    assert info.paired_returns is not None
    assert info.paired_returns.shape == (2000, 3)
    assert np.all(np.isfinite(info.paired_returns))
    np.testing.assert_allclose(info.paired_returns.mean(axis=0), (0.0, 0.5, 0.0), atol=0.09)
    # the returns are the ones the search's statistics average
    np.testing.assert_allclose(info.paired_returns.mean(axis=0), info.values, atol=1e-9)
    assert POMCP(better, sweep).plan(_belief(better), np.random.default_rng(3))[1].paired_returns is None
    plain = PlannerConfig(simulations=600, exploration=1.0)
    _, info = POMCP(better, plain).plan(_belief(better), np.random.default_rng(3), paired_returns=True)
    assert info.paired_returns is None


def test_a_sweep_grows_its_paired_returns_past_the_first_allocation() -> None:
    """A sweep of 30,000 simulations outgrows the rows allocated up front; the default still holds."""
    tied = Bandit((0.0, 0.0, 0.0))
    config = PlannerConfig(simulations=30_000, root_sweep=True, exploration=1.0, default_z=3.0)
    action, info = POMCP(tied, config).plan(_belief(tied), np.random.default_rng(5), default_action=0)
    assert action == 0
    assert info.simulations == 30_000
