"""The compiled hooks a model gets when it brings none of its own: a uniform rollout, a zero leaf
value and no exogenous noise. Kept apart from the interface so that :mod:`harps.core.pomdp.compiled`
can default to them without importing :mod:`harps.core.pomdp.generative`, which builds on it."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


@njit(cache=CACHE_KERNELS)
def uniform_legal_rollout(params: Any, state: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> int:
    """Rollout policy: an action drawn uniformly from the legal ones."""
    count = 0
    for a in range(mask.shape[0]):
        if mask[a]:
            count += 1
    k = int(rng.random() * count)
    if k >= count:  # rng.random() is in [0, 1); guards float rounding only
        k = count - 1
    for a in range(mask.shape[0]):
        if mask[a]:
            if k == 0:
                return a
            k -= 1
    return -1


@njit(cache=CACHE_KERNELS)
def zero_leaf_value(params: Any, state: np.ndarray) -> float:
    """Leaf value estimate: nothing is known beyond the horizon."""
    return 0.0


@njit(cache=CACHE_KERNELS)
def no_exogenous(params: Any, state: np.ndarray, rng: np.random.Generator, active: bool) -> None:
    """Exogenous-noise hook of a model that has nothing to share between actions."""
