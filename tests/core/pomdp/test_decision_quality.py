"""Decision quality of POMCP + the bootstrap filter on whole episodes (seeded, fixed tolerances).

Tiger: the good-policy range is derived, not measured. The belief of a listener is a function
of the difference d between left and right hearings, so the sensible policies are thresholds:
listen until |d| = k, then open the door away from the tiger. ``threshold_policy_value``
solves the Markov chain on d for the discounted value of each k. With accuracy 0.85 and
discount 0.95: k = 1 gives -7.18, k = 2 gives 3.30, k = 3 gives 3.77 (the optimum), k = 4
gives 2.47; opening at once gives -45. The good range is [V(2), V(3)].
"""

from __future__ import annotations

import numpy as np
import pytest

from harps.core.pomdp.episode import run_episode
from harps.core.pomdp.pomcp import POMCP, PlannerConfig
from harps.core.pomdp.problems.rocksample import RockSample
from harps.core.pomdp.problems.tiger import LISTEN, Tiger


def threshold_policy_value(k: int, accuracy: float = 0.85, gamma: float = 0.95) -> float:
    """Discounted value of 'listen until |hearings left - right| = k, then open' from a uniform belief."""
    levels = list(range(-k + 1, k))
    index = {d: i for i, d in enumerate(levels)}
    a = np.eye(len(levels))
    b = np.full(len(levels), -1.0)
    # By symmetry take the tiger on the left: hearing left (d + 1) has probability `accuracy`.
    for d, i in index.items():
        for nd, p in ((d + 1, accuracy), (d - 1, 1 - accuracy)):
            if nd == k:
                b[i] += gamma * p * 10.0  # opens the right door: treasure
            elif nd == -k:
                b[i] += gamma * p * -100.0  # misled into opening the tiger's door
            else:
                a[i, index[nd]] -= gamma * p
    return float(np.linalg.solve(a, b)[index[0]])


def test_threshold_values_are_the_known_ones() -> None:
    assert threshold_policy_value(1) == pytest.approx(-7.175, abs=1e-3)
    assert threshold_policy_value(2) == pytest.approx(3.299, abs=1e-3)
    assert threshold_policy_value(3) == pytest.approx(3.770, abs=1e-3)
    best = max(range(1, 8), key=threshold_policy_value)
    assert best == 3


@pytest.mark.slow
def test_tiger_listens_until_confident_and_plays_well() -> None:
    """300 episodes (seeds 0-299), 1000 simulations per decision, 1000 particles, max backups.

    Tolerances: the mean return lies within 3 standard errors of [V(2), V(3)]; at most 2% of
    door openings happen at a posterior below 0.9 (one net hearing gives 0.85).
    """
    tiger = Tiger()
    planner = POMCP(tiger, PlannerConfig(simulations=1000, exploration=110.0, backup="max"))
    returns = []
    confidences = []
    for seed in range(300):
        episode = run_episode(tiger, planner, seed=seed, particles=1000, keep_beliefs=True)
        returns.append(episode.discounted_return)
        for d in episode.decisions:
            if d.action != LISTEN:
                p_left = 1.0 - d.belief_mean[0]  # state 0 = tiger left, so the mean is P(right)
                confidences.append(max(p_left, 1.0 - p_left))
        assert episode.terminated
    mean = float(np.mean(returns))
    sem = float(np.std(returns, ddof=1) / np.sqrt(len(returns)))
    low, high = threshold_policy_value(2), threshold_policy_value(3)
    print(f"tiger: mean discounted return {mean:.2f} +- {sem:.2f}; good range [{low:.2f}, {high:.2f}]")
    assert low - 3 * sem <= mean <= high + 3 * sem
    beliefs = np.array(confidences)
    assert len(beliefs) == 300
    assert np.mean(beliefs < 0.9) <= 0.02
    assert np.median(beliefs) >= 0.96


def _rocksample_returns(simulations: int, episodes: int = 30) -> np.ndarray:
    rs = RockSample()
    planner = POMCP(rs, PlannerConfig(simulations=simulations, exploration=20.0, max_depth=90))
    return np.array([run_episode(rs, planner, seed=s, particles=2000).discounted_return for s in range(episodes)])


@pytest.mark.slow
def test_rocksample_return_is_positive_and_grows_with_budget() -> None:
    """RockSample(7,8), random legal rollouts, seeds 0-29 paired across budgets of 100 and 1500.

    Walking straight to the exit earns 10 * 0.95 ** 6 = 7.35; the large budget must beat that
    by 2 standard errors, and beat the small budget by 2 paired standard errors.
    """
    small = _rocksample_returns(100)
    large = _rocksample_returns(1500)
    diff = large - small
    paired_sem = float(np.std(diff, ddof=1) / np.sqrt(len(diff)))
    large_sem = float(np.std(large, ddof=1) / np.sqrt(len(large)))
    print(f"rocksample: 100 sims {small.mean():.2f}, 1500 sims {large.mean():.2f} +- {large_sem:.2f}")
    assert small.mean() - 3 * float(np.std(small, ddof=1) / np.sqrt(len(small))) > 0.0
    assert large.mean() - 2 * large_sem > 10 * 0.95**6
    assert diff.mean() > 2 * paired_sem
