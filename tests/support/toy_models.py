"""Tiny deterministic models whose search values are known exactly, for planner tests."""

from __future__ import annotations

import numpy as np
from numba import njit

from harps.core.pomdp.compiled import ModelKernels
from harps.core.pomdp.default_kernels import uniform_legal_rollout, zero_leaf_value
from harps.core.pomdp.generative import GenerativeModel


@njit(cache=True)
def _chain_gen(params, s, a, rng, sp):
    sp[0] = s[0] + 1.0
    return 0, params[1], sp[0] >= params[0], params[2]  # (length, reward, duration, ...)


@njit(cache=True)
def _chain_obs_prob(params, s, a, sp, o):
    return 1.0 if o == 0 else 0.0


@njit(cache=True)
def _one_action(params, s, mask):
    mask[:] = True
    return mask.shape[0]


@njit(cache=True)
def _no_action(params, s, mask):
    mask[:] = False
    return 0


@njit(cache=True)
def constant_leaf(params, s):
    return 5.0


class Chain(GenerativeModel):
    """One action; each step pays ``reward`` and lasts ``duration``; the episode ends after ``length`` steps.

    The value of the root action is exactly sum_{k < length} reward * gamma ** (k * duration)
    (or the truncated sum plus a leaf estimate when the search depth is shorter).
    """

    name = "chain"
    state_dim = 1
    n_actions = 1
    reward_range = (0.0, 1.0)

    def __init__(
        self, length: int = 3, reward: float = 1.0, duration: float = 2.0, discount: float = 0.9, legal: bool = True
    ) -> None:
        self.discount = discount
        self._kernels = ModelKernels.build(
            (float(length), float(reward), float(duration)),
            _chain_gen,
            _chain_obs_prob,
            _one_action if legal else _no_action,
            uniform_legal_rollout,
            zero_leaf_value,
        )

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros((n, 1))


@njit(cache=True)
def _alive_before_end(params, s, mask):
    """Legal only before state ``params[3]``: the chain dead-ends there."""
    alive = s[0] < params[3]
    mask[:] = alive
    return mask.shape[0] if alive else 0


class DeadEnd(Chain):
    """A chain whose states from ``dead_at`` on have no legal action."""

    name = "dead-end"

    def __init__(self, dead_at: int = 1) -> None:
        self.discount = 0.9
        self._kernels = ModelKernels.build(
            (10.0, 1.0, 1.0, float(dead_at)),
            _chain_gen,
            _chain_obs_prob,
            _alive_before_end,
            uniform_legal_rollout,
            zero_leaf_value,
        )


@njit(cache=True)
def _fork_gen(params, s, a, rng, sp):
    if s[0] == 0.0:
        sp[0] = 1.0
        return 0, 0.0, False, 1.0
    return 0, float(a), True, 1.0  # at the fork: action 1 pays 1, action 0 pays 0


@njit(cache=True)
def _fork_legal(params, s, mask):
    if s[0] == 0.0:
        mask[0] = True
        mask[1] = False
        return 1
    mask[:] = True
    return 2


class Fork(GenerativeModel):
    """One forced step, then a choice between reward 0 and reward 1; the episode ends.

    The root value is gamma * 1 under max backups (after the first few simulations) and
    below it under mean backups, which average in the explored 0-reward branch.
    """

    name = "fork"
    state_dim = 1
    n_actions = 2
    reward_range = (0.0, 1.0)
    discount = 0.9

    def __init__(self) -> None:
        self._kernels = ModelKernels.build(
            (0.0,), _fork_gen, _chain_obs_prob, _fork_legal, uniform_legal_rollout, zero_leaf_value
        )

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros((n, 1))


@njit(cache=True)
def _bandit_gen(params, s, a, rng, sp):
    sp[0] = 1.0
    return 0, params[a] + params[3] * rng.standard_normal(), True, 1.0


@njit(cache=True)
def _three_actions(params, s, mask):
    mask[:] = True
    return 3


class Bandit(GenerativeModel):
    """Three one-step arms paying ``means[a]`` plus normal noise of ``sd``; the episode ends."""

    name = "bandit"
    state_dim = 1
    n_actions = 3
    reward_range = (0.0, 1.0)
    discount = 0.9

    def __init__(self, means: tuple[float, float, float], sd: float = 1.0) -> None:
        self._kernels = ModelKernels.build(
            (*map(float, means), float(sd)), _bandit_gen, _chain_obs_prob, _three_actions, uniform_legal_rollout,
            zero_leaf_value,
        )  # fmt: skip

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros((n, 1))
