"""The particle belief and bootstrap filter: exact Bayes on Tiger, resampling, depletion recovery."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from harps.core.errors import BeliefError, SettingError
from harps.core.pomdp.belief import (
    BootstrapFilter,
    FilterConfig,
    ParticleBelief,
    systematic_indices,
    systematic_resample,
)
from harps.core.pomdp.problems.rocksample import (
    FIRST_CHECK,
    OBS_BAD,
    OBS_GOOD,
    RockSample,
)
from harps.core.pomdp.problems.tiger import (
    HEAR_LEFT,
    HEAR_RIGHT,
    LISTEN,
    NOTHING,
    TIGER_LEFT,
    Tiger,
)


def exact_tiger_left(observations: list[int], accuracy: float = 0.85) -> float:
    """Exact posterior P(tiger left) after listening, from a uniform prior."""
    p = 0.5
    for o in observations:
        like_left = accuracy if o == HEAR_LEFT else 1 - accuracy
        like_right = 1 - like_left
        p = p * like_left / (p * like_left + (1 - p) * like_right)
    return p


@pytest.mark.parametrize("threshold", [0.0, 0.5, 1.0], ids=["never-resample", "half", "always"])
def test_filter_matches_exact_bayes_on_tiger(threshold: float) -> None:
    """Seed 7, 20,000 particles: within 4 binomial standard errors of the exact posterior at every step."""
    tiger = Tiger()
    rng = np.random.default_rng(7)
    n = 20_000
    belief = ParticleBelief.from_model(tiger, n, rng)
    filt = BootstrapFilter(tiger, FilterConfig(resample_threshold=threshold))
    observations = [HEAR_LEFT, HEAR_LEFT, HEAR_RIGHT, HEAR_LEFT, HEAR_RIGHT, HEAR_RIGHT, HEAR_RIGHT]
    for k in range(1, len(observations) + 1):
        belief, report = filt.update(belief, LISTEN, observations[k - 1], rng)
        exact = exact_tiger_left(observations[:k])
        estimate = belief.probability(belief.states[:, 0] == TIGER_LEFT)
        tolerance = 4 * np.sqrt(exact * (1 - exact) / n) + 1e-3  # resampling adds a little noise
        assert abs(estimate - exact) < tolerance, (k, estimate, exact)
        assert not report.depleted
        assert np.isfinite(belief.weights).all()
        # evidence is p(o | b, a): under the exact prior predictive
        prior = exact_tiger_left(observations[: k - 1])
        like_left = 0.85 if observations[k - 1] == HEAR_LEFT else 0.15
        predictive = prior * like_left + (1 - prior) * (1 - like_left)
        assert report.evidence == pytest.approx(predictive, abs=0.02)
    if threshold == 1.0:
        assert report.resampled
        assert belief.ess() == pytest.approx(n)
    if threshold == 0.0:
        assert not report.resampled


def test_systematic_resampling_is_low_variance() -> None:
    """Each particle is copied floor(n w) or ceil(n w) times: systematic resampling's guarantee."""
    rng = np.random.default_rng(1)
    weights = rng.random(1000)
    weights /= weights.sum()
    for _ in range(20):
        counts = np.bincount(systematic_indices(weights, rng.random(), 1000), minlength=1000)
        expected = 1000 * weights
        assert np.all(counts >= np.floor(expected) - 1e-9)
        assert np.all(counts <= np.ceil(expected) + 1e-9)
    belief = systematic_resample(ParticleBelief(np.arange(1000.0).reshape(-1, 1), weights), rng)
    assert belief.n == 1000
    assert np.allclose(belief.weights, 1e-3)


def test_depletion_recovers_through_the_reinvigoration_hook() -> None:
    """Every particle says rock 1 is good; a check on the rock's own cell (exact) says bad."""
    rs = RockSample()
    rng = np.random.default_rng(3)
    states = rs.sample_initial(500, rng)
    states[:, 0:2] = rs.config.rocks[1]  # the robot stands on rock 1
    states[:, 2] = 0b10  # only rock 1 good
    belief = ParticleBelief.uniform(states)
    new, report = BootstrapFilter(rs).update(belief, FIRST_CHECK + 1, OBS_BAD, rng)
    assert report.depleted
    assert report.reinvigorated > 0
    assert not report.observation_discarded
    assert report.evidence == 0.0
    assert new.n == 500
    assert np.isfinite(new.weights).all()
    assert new.weights.sum() == pytest.approx(1.0)
    # the posterior agrees with the (exact) observation: no weight on rock 1 being good
    rock1_good = (new.states[:, 2].astype(int) >> 1) & 1 == 1
    assert new.probability(rock1_good) == 0.0
    # and keeps what was known for certain: position and collected rocks
    assert np.all(new.states[:, 0:2] == rs.config.rocks[1])
    assert np.all(new.states[:, 3] == 0)


@pytest.mark.parametrize("seed", range(20))
def test_depletion_recovery_for_any_seed(seed: int) -> None:
    """The same contradiction under 20 seeds: always consistent, never a size change."""
    rs = RockSample()
    rng = np.random.default_rng(seed)
    states = rs.sample_initial(300, rng)
    states[:, 0:2] = rs.config.rocks[1]
    states[:, 2] = 0b10
    new, report = BootstrapFilter(rs).update(ParticleBelief.uniform(states), FIRST_CHECK + 1, OBS_BAD, rng)
    assert report.depleted
    assert new.n == 300
    assert new.probability((new.states[:, 2].astype(int) >> 1) & 1 == 1) == 0.0


class _FewCandidates(RockSample):
    """A hook that proposes fewer candidates than there are particles."""

    def reinvigorate(self, predicted, action, observation, rng):
        return super().reinvigorate(predicted[:7], action, observation, rng)


def test_recovery_keeps_the_number_of_particles() -> None:
    rs = _FewCandidates()
    rng = np.random.default_rng(8)
    states = rs.sample_initial(500, rng)
    states[:, 0:2] = rs.config.rocks[1]
    states[:, 2] = 0b10
    new, report = BootstrapFilter(rs).update(ParticleBelief.uniform(states), FIRST_CHECK + 1, OBS_BAD, rng)
    assert report.depleted
    assert report.resampled
    assert new.n == 500


def test_mixed_in_particles_agree_with_the_observation() -> None:
    """Reinvigoration after resampling only brings particles that fit the latest observation."""
    rs = RockSample()
    rng = np.random.default_rng(9)
    states = rs.sample_initial(2000, rng)
    states[:, 0:2] = rs.config.rocks[1]  # checks of rock 1 are exact here
    belief = ParticleBelief.uniform(states)
    filt = BootstrapFilter(rs, FilterConfig(resample_threshold=1.0, reinvigorate_fraction=0.1))
    new, report = filt.update(belief, FIRST_CHECK + 1, OBS_BAD, rng)
    assert report.resampled
    assert report.reinvigorated == 200
    assert new.probability((new.states[:, 2].astype(int) >> 1) & 1 == 1) == 0.0


def test_depletion_without_a_hook_discards_the_observation() -> None:
    """Tiger has no hook; 'nothing' after listening is impossible for every particle."""
    tiger = Tiger()
    rng = np.random.default_rng(4)
    belief = ParticleBelief.from_model(tiger, 1000, rng)
    before = belief.probability(belief.states[:, 0] == TIGER_LEFT)
    new, report = BootstrapFilter(tiger).update(belief, LISTEN, NOTHING, rng)
    assert report.depleted
    assert report.observation_discarded
    assert report.reinvigorated == 0
    assert new.n == 1000
    assert np.isfinite(new.weights).all()
    assert new.probability(new.states[:, 0] == TIGER_LEFT) == pytest.approx(before)


def test_repeated_contradictions_never_produce_nan() -> None:
    """Exact checks that alternate good / bad: every update after the first is a contradiction."""
    rs = RockSample()
    rng = np.random.default_rng(5)
    states = rs.sample_initial(300, rng)
    states[:, 0:2] = rs.config.rocks[3]  # on rock 3's cell: its check is exact
    belief = ParticleBelief.uniform(states)
    filt = BootstrapFilter(rs, FilterConfig(reinvigorate_fraction=0.1))
    depletions = 0
    for k in range(40):
        obs = OBS_GOOD if k % 2 else OBS_BAD  # a liar alternating answers about the same rock
        belief, report = filt.update(belief, FIRST_CHECK + 3, obs, rng)
        depletions += report.depleted
        assert belief.n == 300
        assert np.isfinite(belief.weights).all()
        assert np.isfinite(belief.states).all()
        assert belief.weights.sum() == pytest.approx(1.0)
        good = belief.probability((belief.states[:, 2].astype(int) >> 3) & 1 == 1)
        assert good == pytest.approx(1.0 if obs == OBS_GOOD else 0.0, abs=1e-12)  # recovered to the latest exact answer
    assert depletions == 39


def test_invalid_beliefs_are_refused() -> None:
    with pytest.raises(BeliefError, match="at least one particle"):
        ParticleBelief.uniform(np.zeros((0, 2)))
    with pytest.raises(BeliefError, match="sum to 1"):
        ParticleBelief(np.zeros((2, 1)), np.array([0.5, 0.7]))
    with pytest.raises(BeliefError, match="do not match"):
        ParticleBelief(np.zeros((2, 1)), np.array([1.0]))
    with pytest.raises(SettingError, match="resample_threshold"):
        BootstrapFilter(Tiger(), FilterConfig(resample_threshold=2.0))


def test_belief_summaries() -> None:
    belief = ParticleBelief(np.array([[0.0, 2.0], [2.0, 4.0]]), np.array([0.25, 0.75]))
    np.testing.assert_allclose(belief.mean(), [1.5, 3.5])
    assert belief.ess() == pytest.approx(1 / (0.25**2 + 0.75**2))


@settings(max_examples=300, deadline=None)
@given(
    weights=arrays(np.float64, st.integers(1, 60), elements=st.floats(0.0, 1e6)).filter(lambda w: w.sum() > 0),
    u=st.floats(0.0, 1.0, exclude_max=True),
    count=st.integers(1, 120),
)
def test_systematic_indices_property(weights: np.ndarray, u: float, count: int) -> None:
    """For any weights, offset and count: valid sorted indices, each count within 1 of count * w."""
    w = weights / weights.sum()
    idx = systematic_indices(w, u, count)
    assert idx.shape == (count,)
    assert np.all(np.diff(idx) >= 0)
    assert idx.min() >= 0
    assert idx.max() < len(w)
    counts = np.bincount(idx, minlength=len(w))
    assert np.all(np.abs(counts - count * w) < 1 + 1e-6)
    assert np.all(w[idx] > 0)  # a particle of weight zero is never copied
