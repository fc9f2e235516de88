"""Model sanity for the validation domains: likelihoods normalise, the generative step agrees
with the likelihood, rewards and terminal handling follow the problem definitions."""

from __future__ import annotations

import numpy as np
import pytest

from harps.core.errors import SettingError
from harps.core.pomdp.problems.rocksample import (
    EAST,
    FIRST_CHECK,
    NORTH,
    OBS_BAD,
    OBS_GOOD,
    OBS_NONE,
    SAMPLE,
    SOUTH,
    WEST,
    RockSample,
    RockSampleConfig,
)
from harps.core.pomdp.problems.tiger import (
    HEAR_LEFT,
    LISTEN,
    NOTHING,
    OPEN_LEFT,
    OPEN_RIGHT,
    TIGER_LEFT,
    TIGER_RIGHT,
    Tiger,
)


def _all_states(model) -> np.ndarray:
    if isinstance(model, Tiger):
        return np.array([[TIGER_LEFT], [TIGER_RIGHT]], dtype=float)
    rng = np.random.default_rng(3)
    states: np.ndarray = model.sample_initial(50, rng)
    states[:, 0] = rng.integers(0, model.config.size, 50)
    states[:, 1] = rng.integers(0, model.config.size, 50)
    states[:, 3] = rng.integers(0, 2**model.n_rocks, 50)
    return states


@pytest.mark.parametrize("model", [Tiger(), RockSample()], ids=["tiger", "rocksample"])
def test_observation_likelihoods_normalise(model) -> None:
    states = _all_states(model)
    n_obs = len(model.observation_names)
    for a in range(model.n_actions):
        nxt = model.predict(states, a, np.random.default_rng(0)).next_states
        total = sum(model.likelihood(states, a, nxt, o) for o in range(n_obs))
        np.testing.assert_allclose(total, 1.0, atol=1e-12, err_msg=f"action {model.action_name(a)}")


@pytest.mark.parametrize("model", [Tiger(), RockSample()], ids=["tiger", "rocksample"])
def test_generated_observations_follow_the_likelihood(model) -> None:
    """Frequencies of gen's observations match obs_prob within 5 standard errors (seeded)."""
    rng = np.random.default_rng(11)
    n = 20_000
    for state in _all_states(model)[:3]:  # Tiger: both states; RockSample: three random ones
        states = np.repeat(state[None, :], n, axis=0)
        for a in range(model.n_actions):
            pred = model.predict(states, a, rng)
            for o in range(len(model.observation_names)):
                p = float(model.likelihood(states[:1], a, pred.next_states[:1], o)[0])
                freq = float(np.mean(pred.observations == o))
                tol = 5 * np.sqrt(max(p * (1 - p), 1e-12) / n) + 1e-9
                assert abs(freq - p) <= tol, (state, model.action_name(a), o, freq, p)


def test_tiger_rewards_and_terminal() -> None:
    tiger = Tiger()
    rng = np.random.default_rng(0)
    left = np.array([TIGER_LEFT], dtype=float)
    listen = tiger.step(left, LISTEN, rng)
    assert (listen.reward, listen.terminal, listen.duration) == (-1.0, False, 1.0)
    assert listen.next_state[0] == TIGER_LEFT
    eaten = tiger.step(left, OPEN_LEFT, rng)
    assert (eaten.reward, eaten.terminal, eaten.observation) == (-100.0, True, NOTHING)
    rich = tiger.step(left, OPEN_RIGHT, rng)
    assert (rich.reward, rich.terminal) == (10.0, True)
    assert tiger.likelihood(left, LISTEN, left, HEAR_LEFT)[0] == pytest.approx(0.85)
    assert tiger.discount == 0.95


def test_tiger_initial_distribution_is_even() -> None:
    states = Tiger().sample_initial(40_000, np.random.default_rng(5))
    assert abs(states[:, 0].mean() - 0.5) < 5 * 0.5 / np.sqrt(40_000)


def _rs_state(x: int, y: int, good: int = 0, collected: int = 0) -> np.ndarray:
    return np.array([x, y, good, collected], dtype=float)


def test_rocksample_silver_instance() -> None:
    rs = RockSample()
    assert rs.n_actions == 13
    assert rs.n_rocks == 8
    assert rs.config.rocks[3] == (6, 3)
    assert rs.config.start == (0, 3)
    init = rs.sample_initial(4000, np.random.default_rng(2))
    assert np.all(init[:, :2] == [0, 3])
    assert np.all(init[:, 3] == 0)
    good_fraction = np.mean([(int(g) >> i) & 1 for g in init[:, 2] for i in range(8)])
    assert abs(good_fraction - 0.5) < 0.02


def test_rocksample_legal_actions() -> None:
    rs = RockSample()
    corner = rs.legal_actions(_rs_state(0, 0))
    assert NORTH in corner
    assert EAST in corner
    assert SOUTH not in corner
    assert WEST not in corner
    assert SAMPLE not in corner  # no rock at (0, 0)
    on_rock = rs.legal_actions(_rs_state(2, 0))  # rock 0
    assert SAMPLE in on_rock
    collected = rs.legal_actions(_rs_state(2, 0, collected=0b1))
    assert SAMPLE not in collected
    assert FIRST_CHECK not in collected
    assert FIRST_CHECK + 1 in collected
    top_right = rs.legal_actions(_rs_state(6, 6))
    assert NORTH not in top_right
    assert EAST in top_right


def test_rocksample_sampling_exit_and_checks() -> None:
    rs = RockSample()
    rng = np.random.default_rng(0)
    good = rs.step(_rs_state(2, 0, good=0b1), SAMPLE, rng)
    assert good.reward == 10.0
    assert not good.terminal
    assert int(good.next_state[2]) & 1 == 0
    assert int(good.next_state[3]) & 1 == 1
    bad = rs.step(_rs_state(2, 0, good=0b0), SAMPLE, rng)
    assert bad.reward == -10.0
    exit_ = rs.step(_rs_state(6, 2), EAST, rng)
    assert (exit_.reward, exit_.terminal) == (10.0, True)
    moved = rs.step(_rs_state(3, 2), WEST, rng)
    assert tuple(moved.next_state[:2]) == (2, 2)
    assert moved.observation == OBS_NONE
    # A check on the rock's own cell is exact; at distance 20 it is right with probability 0.75.
    on = _rs_state(2, 0, good=0b1)
    assert rs.likelihood(on, FIRST_CHECK, on, OBS_GOOD)[0] == pytest.approx(1.0)
    far = RockSample(RockSampleConfig(size=21, rocks=((20, 0),), start=(0, 0)))
    s = _rs_state(0, 0, good=0b1)
    assert far.likelihood(s, FIRST_CHECK, s, OBS_GOOD)[0] == pytest.approx(0.75)
    assert far.likelihood(s, FIRST_CHECK, s, OBS_BAD)[0] == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("config", "message"),
    [
        (RockSampleConfig(size=3, rocks=((3, 0),)), "outside"),
        (RockSampleConfig(size=3, rocks=((1, 1), (1, 1)), start=(0, 0)), "share a cell"),
        (RockSampleConfig(size=0, rocks=()), "size"),
    ],
)
def test_rocksample_rejects_bad_instances(config, message) -> None:
    with pytest.raises(SettingError, match=message):
        RockSample(config)


def test_random_instance_is_valid() -> None:
    config = RockSampleConfig.random_instance(5, 6, np.random.default_rng(4))
    rs = RockSample(config)
    assert rs.n_rocks == 6
    assert len(set(config.rocks)) == 6


def test_bad_state_shape_and_action_are_refused() -> None:
    rs = RockSample()
    with pytest.raises(ValueError, match="shape"):
        rs.predict(np.zeros((3, 2)), 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="out of range"):
        rs.predict(np.zeros((3, 4)), 99, np.random.default_rng(0))
