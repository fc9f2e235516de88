"""The baseline policies: a random walk, a belief follower and a clairvoyant bound."""

from __future__ import annotations

import numpy as np
import pytest

from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.mission.events import Decision
from harps.core.mission.policies import HeuristicPolicy, PolicyName, RandomPolicy
from harps.core.mission.session import Session, SessionConfig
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
    assert policy.densest_node(model, belief) == far
    dest = policy.choose(model, belief, 20)
    moves = model.roads.destinations(20)
    distances = {int(m): float(np.hypot(*(model.roads.nodes[m] - model.roads.nodes[far]))) for m in moves}
    assert distances[dest] == min(distances.values())


@pytest.mark.parametrize("policy", ["random", "heuristic", "clairvoyant"])
def test_a_baseline_flies_a_whole_trial_asking_nothing(policy: PolicyName) -> None:
    events: list = []
    Session(SC, SessionConfig(policy=policy, human="sim"), seed=3).run(events.append)
    decisions = [e for e in events if isinstance(e, Decision)]
    assert decisions and all(d.source == policy and d.question_id == -1 and d.simulations == 0 for d in decisions)


def test_the_clairvoyant_bound_captures_every_target_of_these_seeds_soon() -> None:
    # It knows the target's path: on seeds 1-12 it captured every target, within two minutes.
    times = []
    for seed in range(1, 13):
        ended = Session(SC, SessionConfig(policy="clairvoyant", human="none"), seed=seed).run()
        assert ended.captured, seed
        times.append(ended.t)
    assert max(times) < 120.0
