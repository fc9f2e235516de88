"""Tiger (Kaelbling, Littman & Cassandra 1998), the episodic variant: the episode ends when a door opens.

State: ``[tiger]`` with 0 = tiger behind the left door, 1 = behind the right door.
Actions: 0 listen, 1 open left, 2 open right. Observations: 0 hear left, 1 hear right,
2 nothing (after opening a door).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from harps.core.errors import SettingError
from harps.core.pomdp.compiled import ModelKernels
from harps.core.pomdp.default_kernels import uniform_legal_rollout, zero_leaf_value
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
HEAR_LEFT, HEAR_RIGHT, NOTHING = 0, 1, 2
TIGER_LEFT, TIGER_RIGHT = 0, 1


@dataclass(frozen=True)
class TigerConfig:
    """Parameters of the Tiger problem."""

    listen_accuracy: float = 0.85
    """Probability that listening reports the tiger's true side."""
    listen_reward: float = -1.0
    """Reward for listening."""
    tiger_reward: float = -100.0
    """Reward for opening the tiger's door."""
    treasure_reward: float = 10.0
    """Reward for opening the other door."""
    discount: float = 0.95
    """Discount per step."""


@njit(cache=CACHE_KERNELS)
def _gen(
    params: Any, s: np.ndarray, a: int, rng: np.random.Generator, sp: np.ndarray
) -> tuple[int, float, bool, float]:
    accuracy, r_listen, r_tiger, r_treasure = params
    tiger = int(s[0])
    if a == LISTEN:
        correct = rng.random() < accuracy
        heard_left = (tiger == TIGER_LEFT) == correct
        return (HEAR_LEFT if heard_left else HEAR_RIGHT), r_listen, False, 1.0
    opened = TIGER_LEFT if a == OPEN_LEFT else TIGER_RIGHT
    return NOTHING, (r_tiger if opened == tiger else r_treasure), True, 1.0


@njit(cache=CACHE_KERNELS)
def _obs_prob(params: Any, s: np.ndarray, a: int, sp: np.ndarray, o: int) -> float:
    accuracy: float = params[0]
    if a != LISTEN:
        return 1.0 if o == NOTHING else 0.0
    if o == NOTHING:
        return 0.0
    tiger = int(sp[0])
    truthful = (o == HEAR_LEFT) == (tiger == TIGER_LEFT)
    return accuracy if truthful else 1.0 - accuracy


@njit(cache=CACHE_KERNELS)
def _legal(params: Any, s: np.ndarray, mask: np.ndarray) -> int:
    mask[:] = True
    count: int = mask.shape[0]
    return count


class Tiger(GenerativeModel):
    """The Tiger POMDP; the tiger is behind either door with probability 1/2."""

    name = "tiger"
    state_dim = 1
    n_actions = 3
    action_names = ("listen", "open-left", "open-right")
    observation_names = ("hear-left", "hear-right", "nothing")

    def __init__(self, config: TigerConfig | None = None) -> None:
        self.config = config or TigerConfig()
        c = self.config
        if not 0.0 <= c.listen_accuracy <= 1.0:
            raise SettingError(f"tiger: listen_accuracy must lie in [0, 1], got {c.listen_accuracy}")
        self.discount = c.discount
        self.reward_range = (min(c.tiger_reward, c.listen_reward), max(c.treasure_reward, c.listen_reward))
        params = (float(c.listen_accuracy), float(c.listen_reward), float(c.tiger_reward), float(c.treasure_reward))
        self._kernels = ModelKernels.build(params, _gen, _obs_prob, _legal, uniform_legal_rollout, zero_leaf_value)

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return rng.integers(0, 2, size=(n, 1)).astype(np.float64)


@njit(cache=CACHE_KERNELS)
def fully_observed_rollout(params: Any, s: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> int:
    """Rollout that opens the tiger-free door of the simulated state (a fully observable policy).

    Its value is the MDP value, an optimistic leaf estimate (as POMDPs.jl's ``FORollout``):
    random rollouts open the tiger's door a third of the time, which makes listening look
    worse than it is at small simulation budgets.
    """
    return OPEN_RIGHT if int(s[0]) == TIGER_LEFT else OPEN_LEFT
