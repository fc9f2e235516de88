"""RockSample(n, k) (Smith & Simmons 2004) with the legal-action conventions of Silver & Veness (2010).

State: ``[x, y, good, collected]``: the robot's cell (x east, y north, 0-based) and two bit
masks over the rocks (rock i good / already sampled). Actions: 0 north, 1 east, 2 south,
3 west, 4 sample, 5 + i check rock i. Observations: 0 none, 1 good, 2 bad.

Moving east from the last column exits the grid (+10, terminal). Sampling a good rock gives
+10, a bad one -10; a sampled rock becomes bad. Checking rock i reports its state correctly
with efficiency ``(1 + 2 ** (-d / d0)) / 2`` at distance d (d0: half-efficiency distance).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from harps.core.errors import SettingError
from harps.core.pomdp.compiled import ModelKernels
from harps.core.pomdp.default_kernels import uniform_legal_rollout, zero_leaf_value
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

NORTH, EAST, SOUTH, WEST, SAMPLE, FIRST_CHECK = 0, 1, 2, 3, 4, 5
OBS_NONE, OBS_GOOD, OBS_BAD = 0, 1, 2

SILVER_7_8_ROCKS: tuple[tuple[int, int], ...] = ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6))
"""Rock positions of the RockSample(7,8) instance of Silver & Veness (2010)."""


@dataclass(frozen=True)
class RockSampleConfig:
    """Parameters of a RockSample instance; the defaults are Silver & Veness's (7,8)."""

    size: int = 7
    """Grid side n."""
    rocks: tuple[tuple[int, int], ...] = field(default=SILVER_7_8_ROCKS)
    """Rock cells (x, y); k = len(rocks)."""
    start: tuple[int, int] = (0, 3)
    """The robot's start cell."""
    half_efficiency_distance: float = 20.0
    """Distance at which a check is right with probability 0.75."""
    exit_reward: float = 10.0
    """Reward for leaving the grid to the east."""
    good_reward: float = 10.0
    """Reward for sampling a good rock."""
    bad_reward: float = -10.0
    """Reward for sampling a bad rock."""
    good_probability: float = 0.5
    """Prior probability that each rock is good."""
    discount: float = 0.95
    """Discount per step."""

    @classmethod
    def random_instance(cls, size: int, n_rocks: int, rng: np.random.Generator) -> RockSampleConfig:
        """RockSample(size, n_rocks) with rocks on distinct random cells, starting mid-west."""
        if n_rocks > size * size - 1:
            raise SettingError(f"rocksample: {n_rocks} rocks do not fit on a {size}x{size} grid")
        start = (0, size // 2)
        cells = [(x, y) for x in range(size) for y in range(size) if (x, y) != start]
        picks = rng.choice(len(cells), size=n_rocks, replace=False)
        return cls(size=size, rocks=tuple(cells[i] for i in picks), start=start)


@njit(cache=CACHE_KERNELS)
def _efficiency(params: Any, x: int, y: int, rock: int) -> float:
    rocks = params[1]
    half = params[3]
    dx = float(rocks[rock, 0] - x)
    dy = float(rocks[rock, 1] - y)
    efficiency: float = 0.5 * (1.0 + 2.0 ** (-np.sqrt(dx * dx + dy * dy) / half))
    return efficiency


@njit(cache=CACHE_KERNELS)
def _gen(
    params: Any, s: np.ndarray, a: int, rng: np.random.Generator, sp: np.ndarray
) -> tuple[int, float, bool, float]:
    size, rocks, grid, half, r_exit, r_good, r_bad = params
    x = int(s[0])
    y = int(s[1])
    good = int(s[2])
    collected = int(s[3])
    if a == NORTH:
        if y + 1 < size:
            sp[1] = y + 1
        return OBS_NONE, 0.0, False, 1.0
    if a == EAST:
        if x + 1 >= size:
            return OBS_NONE, r_exit, True, 1.0
        sp[0] = x + 1
        return OBS_NONE, 0.0, False, 1.0
    if a == SOUTH:
        if y > 0:
            sp[1] = y - 1
        return OBS_NONE, 0.0, False, 1.0
    if a == WEST:
        if x > 0:
            sp[0] = x - 1
        return OBS_NONE, 0.0, False, 1.0
    if a == SAMPLE:
        rock = grid[x, y]
        if rock < 0 or (collected >> rock) & 1:
            return OBS_NONE, r_bad, False, 1.0  # illegal here; never chosen by the planner
        bit = 1 << rock
        sp[3] = collected | bit
        if good & bit:
            sp[2] = good & ~bit
            return OBS_NONE, r_good, False, 1.0
        return OBS_NONE, r_bad, False, 1.0
    rock = a - FIRST_CHECK
    is_good = (good >> rock) & 1
    correct = rng.random() < _efficiency(params, x, y, rock)
    if is_good == correct:
        return OBS_GOOD, 0.0, False, 1.0
    return OBS_BAD, 0.0, False, 1.0


@njit(cache=CACHE_KERNELS)
def _obs_prob(params: Any, s: np.ndarray, a: int, sp: np.ndarray, o: int) -> float:
    if a < FIRST_CHECK:
        return 1.0 if o == OBS_NONE else 0.0
    if o == OBS_NONE:
        return 0.0
    rock = a - FIRST_CHECK
    eff = _efficiency(params, int(s[0]), int(s[1]), rock)
    is_good = (int(s[2]) >> rock) & 1
    if (o == OBS_GOOD) == (is_good == 1):
        return eff
    return 1.0 - eff


@njit(cache=CACHE_KERNELS)
def _legal(params: Any, s: np.ndarray, mask: np.ndarray) -> int:
    size = params[0]
    grid = params[2]
    x = int(s[0])
    y = int(s[1])
    collected = int(s[3])
    mask[NORTH] = y + 1 < size
    mask[EAST] = True
    mask[SOUTH] = y > 0
    mask[WEST] = x > 0
    rock = grid[x, y]
    mask[SAMPLE] = rock >= 0 and not (collected >> rock) & 1
    count = int(mask[NORTH]) + 1 + int(mask[SOUTH]) + int(mask[WEST]) + int(mask[SAMPLE])
    for i in range(mask.shape[0] - FIRST_CHECK):
        free = not (collected >> i) & 1
        mask[FIRST_CHECK + i] = free
        count += int(free)
    return count


class RockSample(GenerativeModel):
    """RockSample(n, k); see the module docstring for states, actions and observations."""

    name = "rocksample"
    state_dim = 4
    observation_names = ("none", "good", "bad")

    def __init__(self, config: RockSampleConfig | None = None) -> None:
        self.config = c = config or RockSampleConfig()
        if c.size < 1:
            raise SettingError(f"rocksample: size must be at least 1, got {c.size}")
        if len(c.rocks) > 53:  # the bit masks live in float64, exact for integers below 2**53
            raise SettingError(f"rocksample: at most 53 rocks fit the state's bit masks, got {len(c.rocks)}")
        cells = [tuple(r) for r in c.rocks]
        for x, y in cells + [tuple(c.start)]:
            if not (0 <= x < c.size and 0 <= y < c.size):
                raise SettingError(f"rocksample: cell ({x}, {y}) lies outside the {c.size}x{c.size} grid")
        if len(set(cells)) != len(cells):
            raise SettingError("rocksample: two rocks share a cell")
        self.n_rocks = len(cells)
        self.n_actions = FIRST_CHECK + self.n_rocks
        self.action_names = ("north", "east", "south", "west", "sample") + tuple(
            f"check-{i}" for i in range(self.n_rocks)
        )
        self.discount = c.discount
        self.reward_range = (min(c.bad_reward, 0.0), max(c.good_reward, c.exit_reward))
        rocks = np.array(cells, dtype=np.int64).reshape(-1, 2)
        grid = np.full((c.size, c.size), -1, dtype=np.int64)
        for i, (x, y) in enumerate(cells):
            grid[x, y] = i
        params = (
            int(c.size),
            rocks,
            grid,
            float(c.half_efficiency_distance),
            float(c.exit_reward),
            float(c.good_reward),
            float(c.bad_reward),
        )
        self._kernels = ModelKernels.build(params, _gen, _obs_prob, _legal, uniform_legal_rollout, zero_leaf_value)

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def _random_rocks(self, n: int, rng: np.random.Generator) -> np.ndarray:
        bits = rng.random((n, self.n_rocks)) < self.config.good_probability
        codes: np.ndarray = (bits * (1 << np.arange(self.n_rocks, dtype=np.int64))).sum(axis=1)
        return codes.astype(np.float64)

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        states = np.zeros((n, 4), dtype=np.float64)
        states[:, 0], states[:, 1] = self.config.start
        states[:, 2] = self._random_rocks(n, rng)
        return states

    def reinvigorate(
        self, predicted: np.ndarray, action: int, observation: int, rng: np.random.Generator
    ) -> np.ndarray | None:
        """Keep the (fully observed) position and collected rocks; redraw which rocks are good."""
        fresh = np.array(predicted, dtype=np.float64, copy=True)
        collected = fresh[:, 3].astype(np.int64)
        fresh[:, 2] = (self._random_rocks(len(fresh), rng).astype(np.int64) & ~collected).astype(np.float64)
        return fresh
