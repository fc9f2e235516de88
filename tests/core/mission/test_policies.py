"""The baseline policies: a random walk, a belief follower and a clairvoyant bound."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.errors import SettingError
from harps.core.mission.events import Decision, Event
from harps.core.mission.policies import HeuristicPolicy, PolicyName, RandomPolicy
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import harps_search
from harps.core.planning.tie_breaks import centroid_preference
from harps.core.pomdp.belief import ParticleBelief

SC = load_scenario("default")


def test_the_random_walk_picks_every_move_about_equally_often() -> None:
    model = HarpsModel(SC, start_node=20)
    policy = RandomPolicy(np.random.default_rng(4))
    belief = ParticleBelief.from_model(model, 10, np.random.default_rng(0))
    moves = model.roads.destinations(20)
    picks = [policy.choose(model, belief, 20) for _ in range(6000)]
    counts = np.array([picks.count(int(m)) for m in moves])
    assert set(picks) == {int(m) for m in moves}
    # 6000 draws over the moves: each count within 5 standard deviations of uniform
    expected = 6000 / len(moves)
    assert np.all(np.abs(counts - expected) < 5 * np.sqrt(expected))


def test_the_heuristic_flies_toward_the_densest_intersection() -> None:
    model = HarpsModel(SC, start_node=20)
    states = model.sample_initial(1000, np.random.default_rng(1))
    nodes = model.roads.nodes
    gaps = [min(np.hypot(*(nodes[k] - nodes[j])) for j in range(len(nodes)) if j != k) for k in range(len(nodes))]
    far = int(np.argmax(gaps))  # the intersection farthest from any other: no neighbour shares its mass
    states[:600, TARGET_X], states[:600, TARGET_Y] = nodes[far]
    belief = ParticleBelief.uniform(states)
    policy = HeuristicPolicy(150.0)
    assert int(np.argmax(model.node_mass(belief, 150.0))) == far
    dest = policy.choose(model, belief, 20)
    moves = model.roads.destinations(20)
    distances = {int(m): float(np.hypot(*(model.roads.nodes[m] - model.roads.nodes[far]))) for m in moves}
    assert distances[dest] == min(distances.values())


@pytest.mark.parametrize("policy", ["random", "heuristic", "clairvoyant"])
def test_a_baseline_flies_a_whole_trial_asking_nothing(policy: PolicyName) -> None:
    events: list[Event] = []
    Session(SC, SessionConfig(policy=policy, human="sim"), seed=3).run(events.append)
    decisions = [e for e in events if isinstance(e, Decision)]
    assert decisions
    assert all(d.source == policy and d.question_id == -1 and d.simulations == 0 for d in decisions)


def test_the_clairvoyant_bound_captures_every_target_of_these_seeds_soon() -> None:
    # It knows the target's path: on seeds 1-12 it captured every target, within two minutes.
    times = []
    for seed in range(1, 13):
        ended = Session(SC, SessionConfig(policy="clairvoyant", human="none"), seed=seed).run()
        assert ended.captured, seed
        times.append(ended.t)
    assert max(times) < 120.0


def _check_moves(config: SessionConfig, expected: Callable[[Session, int], int]) -> None:
    """Eight decisions of seed 3, each flying to ``expected(session, node)``; the question under
    the move is still the search's (the operator is asked as usual)."""
    session = Session(SC, config, seed=3)
    checked = asked = 0
    while not session.finished and checked < 8:
        if session.action_end is None:
            node = session.world.drone_node
            plan = session.planning.maker.plan_now(session.model, session.belief, np.random.default_rng(checked))
            parts = plan.model.parts(plan.action, node)
            assert parts.destination == expected(session, node)
            asked += parts.question_id is not None
            checked += 1
        session.step()
    assert checked == 8
    assert asked > 0


def test_a_search_with_the_heuristic_as_default_keeps_it_unless_it_finds_better() -> None:
    """An unreachable threshold keeps the heuristic's move at every decision."""
    search = harps_search(simulations=300, default_z=1e9)
    config = SessionConfig(human="sim", default_move="heuristic", tie_break="none", search=search)
    heuristic = HeuristicPolicy(SC.sensor.detect_m)
    _check_moves(config, lambda session, node: heuristic.choose(session.model, session.belief, node))
    with pytest.raises(SettingError, match="default_move"):
        SessionConfig(default_move="nearest")  # type: ignore[arg-type]


def test_a_centroid_tie_break_with_every_move_tied_flies_nearest_the_belief_mean() -> None:
    """An unreachable threshold makes every move a tie: each decision is the move ending nearest
    the belief's mean."""

    def nearest(session: Session, node: int) -> int:
        mean = session.belief.weights @ session.belief.states[:, [TARGET_X, TARGET_Y]]
        moves = session.model.roads.destinations(node)
        return int(moves[np.argmin(np.hypot(*(session.model.roads.nodes[moves] - mean).T))])

    config = SessionConfig(human="sim", tie_break="centroid", search=harps_search(simulations=300, default_z=1e9))
    _check_moves(config, nearest)
    with pytest.raises(SettingError, match="tie_break"):
        SessionConfig(tie_break="densest")  # type: ignore[arg-type]
    with pytest.raises(SettingError, match="not both"):
        SessionConfig(tie_break="centroid", default_move="heuristic")
    with pytest.raises(SettingError, match="tie_break='none'"):
        SessionConfig(default_move="heuristic")  # the default tie-break is on
    with pytest.raises(SettingError, match="root_sweep"):
        SessionConfig(tie_break="centroid", search=harps_search(root_sweep=False))


def test_the_centroid_preference_ranks_every_action_by_its_move() -> None:
    """One score per action; the actions of one move (its question variants) share it; an empty
    move slot scores below every real move."""
    session = Session(SC, SessionConfig(human="none"), seed=4)
    model, node = session.model, session.world.drone_node
    score = centroid_preference(model, session.belief, node)
    assert score.shape == (model.n_actions,)
    assert np.all(np.isfinite(score))
    by_move = score.reshape(-1, model.slots)
    assert np.all(by_move == by_move[:, :1])
    row = model.moves[node]
    mean = session.belief.weights @ session.belief.states[:, [TARGET_X, TARGET_Y]]
    distance = np.hypot(*(model.roads.nodes[row[row >= 0]] - mean).T)
    np.testing.assert_allclose(by_move[row >= 0, 0], -distance)  # nearer the mean, preferred
    if np.any(row < 0):
        assert by_move[row < 0, 0].max() < by_move[row >= 0, 0].min()


def test_while_the_planner_is_on_standby_the_heuristic_decides_then_the_planner() -> None:
    """The live console's first start: until the standby check says ready, each decision is the
    belief heuristic's (logged as such, nothing planned ahead); from then on the planner's."""
    calls: list[int] = []

    def busy() -> bool:
        calls.append(1)
        return len(calls) <= 2

    config = SessionConfig(human="none", planner="predictive").with_budget(simulations=200, particles=2000)
    session = Session(SC, config, seed=5, standby=busy)
    heuristic = HeuristicPolicy(SC.sensor.detect_m)
    decisions: list[Decision] = []
    while not session.finished and len(decisions) < 5:
        expected = heuristic.choose(session.model, session.belief, session.world.drone_node)
        deciding = session.action_end is None
        decisions.extend(e for e in session.step() if isinstance(e, Decision))
        if deciding and len(decisions) <= 2:
            assert decisions[-1].destination == expected
            assert session.planning.forecast is None
    assert [d.source for d in decisions] == ["heuristic", "heuristic", "search", "predicted", "predicted"]
    assert len(calls) == 3  # asked until ready, never again


def test_a_failed_warm_up_child_is_reported_and_the_planner_decides() -> None:
    import sys

    from harps.core.mission.warmup import PlannerWarmup

    warmup = PlannerWarmup([sys.executable, "-c", "raise SystemExit(3)"])
    while warmup.busy():
        pass
    assert warmup.failed == 3
    assert not warmup.busy()
    ok = PlannerWarmup([sys.executable, "-c", "pass"])
    while ok.busy():
        pass
    assert ok.failed is None
