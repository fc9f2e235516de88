"""Weighted particle belief and a bootstrap particle filter built from small parts.

The parts are plain functions (predict, reweight, resample) so a domain with its own update
schedule (the HARPS filter sub-steps every simulated second) composes them differently
without copying them. :class:`BootstrapFilter` is the standard composition:
predict with the generative model, reweight by the observation likelihood, resample
systematically when the effective sample size falls below a threshold.

Depletion (every particle contradicted by the observation) never yields NaN or an empty
belief: the filter asks the model's reinvigoration hook for fresh candidates and, failing
that, keeps the prediction and reports that the observation was discarded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from harps.core.errors import BeliefError, SettingError
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


@dataclass(frozen=True)
class ParticleBelief:
    """Weighted particles: ``states`` (n, d) float64 and ``weights`` (n,) summing to 1."""

    states: np.ndarray
    """One state per row."""
    weights: np.ndarray
    """Normalised, non-negative weights."""
    ancestors: np.ndarray | None = None
    """(n,) int64 when tracked (see :meth:`tagged`): the row, at the last tagging, of the particle
    each one descends from; -1 for a particle drawn fresh since (depletion, reinvigoration)."""

    def __post_init__(self) -> None:
        if self.states.ndim != 2 or self.states.shape[0] == 0:
            raise BeliefError(f"a belief needs at least one particle, shape (n, d); got {self.states.shape}")
        if self.weights.shape != (self.states.shape[0],):
            raise BeliefError(f"weights of shape {self.weights.shape} do not match {self.states.shape[0]} particles")
        total = float(self.weights.sum())
        if not np.isfinite(total) or abs(total - 1.0) > 1e-6 or bool(np.any(self.weights < 0)):
            raise BeliefError(f"weights must be non-negative and sum to 1 (sum {total})")
        if self.ancestors is not None and self.ancestors.shape != self.weights.shape:
            raise BeliefError(
                f"ancestors of shape {self.ancestors.shape} do not match {self.states.shape[0]} particles"
            )

    def tagged(self) -> ParticleBelief:
        """This belief with each particle's ancestor set to its own row: the updates that follow
        keep track of which of these rows each later particle descends from."""
        return ParticleBelief(self.states, self.weights, np.arange(self.n, dtype=np.int64))

    def descended(self, rows: np.ndarray) -> np.ndarray | None:
        """The ancestors of particles taken from ``rows`` of this belief (None when untracked)."""
        return None if self.ancestors is None else self.ancestors[rows]

    @classmethod
    def uniform(cls, states: np.ndarray) -> ParticleBelief:
        """Equally weighted particles."""
        arr = np.ascontiguousarray(states, dtype=np.float64)
        n = arr.shape[0] if arr.ndim == 2 else 0
        return cls(arr, np.full(n, 1.0 / max(n, 1)))

    @classmethod
    def from_model(cls, model: GenerativeModel, n: int, rng: np.random.Generator) -> ParticleBelief:
        """``n`` equally weighted particles from the model's initial distribution."""
        return cls.uniform(model.sample_initial(n, rng))

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.states.shape[0])

    def ess(self) -> float:
        """Effective sample size 1 / sum(w^2), between 1 and n."""
        return float(1.0 / np.dot(self.weights, self.weights))

    def mean(self) -> np.ndarray:
        """Weighted mean state."""
        mean: np.ndarray = self.weights @ self.states
        return mean

    def probability(self, mask: np.ndarray) -> float:
        """Total weight of the particles selected by a boolean mask."""
        return float(self.weights[mask].sum())


@dataclass(frozen=True)
class FilterConfig:
    """Settings of the bootstrap filter."""

    resample_threshold: float = 0.5
    """Resample when the effective sample size falls below this fraction of the particles."""
    reinvigorate_fraction: float = 0.0
    """Fraction of particles replaced by the model's reinvigoration proposals after each resample."""
    collapse_ess: float = 0.005
    """An update that leaves fewer effective particles than this fraction of them has collapsed
    (10 of 2000): the survivors are resampled and :attr:`collapse_refresh` of them replaced by
    proposals that fit the evidence, as after a depletion, so a few particles do not stand for
    the whole belief."""
    collapse_refresh: float = 0.5
    """Fraction of the particles replaced by proposals after a collapse."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.resample_threshold <= 1.0:
            raise SettingError(f"resample_threshold must lie in [0, 1], got {self.resample_threshold}")
        if not 0.0 <= self.reinvigorate_fraction < 1.0:
            raise SettingError(f"reinvigorate_fraction must lie in [0, 1), got {self.reinvigorate_fraction}")
        if not 0.0 <= self.collapse_ess < 1.0:
            raise SettingError(f"collapse_ess must lie in [0, 1), got {self.collapse_ess}")
        if not 0.0 <= self.collapse_refresh < 1.0:
            raise SettingError(f"collapse_refresh must lie in [0, 1), got {self.collapse_refresh}")


@dataclass(frozen=True)
class UpdateReport:
    """What one filter update did, for logs and tests."""

    ess: float
    """Effective sample size after reweighting (before any resampling)."""
    evidence: float
    """Mean likelihood of the observation under the predicted particles, p(o | b, a) estimate."""
    resampled: bool
    """True when the particles were resampled."""
    depleted: bool
    """True when no predicted particle was consistent with the observation."""
    collapsed: bool
    """True when the evidence left fewer effective particles than ``FilterConfig.collapse_ess``
    (and some were consistent with it): the belief was refreshed with proposals."""
    reinvigorated: int
    """Number of particles that came from the reinvigoration hook."""
    observation_discarded: bool
    """True when nothing could explain the observation and it was ignored."""


@njit(cache=CACHE_KERNELS, nogil=True)
def systematic_indices(weights: np.ndarray, u0: float, count: int) -> np.ndarray:
    """Systematic resampling: ``count`` indices from non-negative weights and one draw ``u0`` in [0, 1).

    Pointer k sits at (u0 + k) / count of the total weight and picks the particle whose
    interval [C(j-1), C(j)) of the running sum contains it, so a zero-weight particle is never
    picked and particle j is picked floor or ceil of count * w(j) times.
    """
    n = weights.shape[0]
    out = np.empty(count, dtype=np.int64)
    total = 0.0
    for w in weights:  # the same summation order as the running sum below
        total += w
    step = total / count
    cumulative = weights[0]
    j = 0
    for i in range(count):
        u = (u0 + i) * step
        while u >= cumulative and j < n - 1:
            j += 1
            cumulative += weights[j]
        while weights[j] == 0.0 and j > 0:  # rounding at the very end of the sum
            j -= 1
        out[i] = j
    return out


def systematic_resample(belief: ParticleBelief, rng: np.random.Generator, count: int | None = None) -> ParticleBelief:
    """``count`` (default: as many as now) equally weighted particles drawn systematically by weight."""
    n = belief.n if count is None else int(count)
    idx = systematic_indices(belief.weights, rng.random(), n)
    return ParticleBelief(np.ascontiguousarray(belief.states[idx]), np.full(n, 1.0 / n), belief.descended(idx))


def predict(model: GenerativeModel, belief: ParticleBelief, action: int, rng: np.random.Generator) -> np.ndarray:
    """Sample each particle's successor under ``action``; the weights are unchanged."""
    return model.predict(belief.states, action, rng).next_states


def reweight(
    model: GenerativeModel,
    states: np.ndarray,
    action: int,
    next_states: np.ndarray,
    observation: int,
    weights: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Multiply ``weights`` by the observation likelihood; return (unnormalised weights, their sum)."""
    lik = checked_likelihood(model, model.likelihood(states, action, next_states, observation))
    new = weights * lik
    return new, float(new.sum())


def checked_likelihood(model: GenerativeModel, lik: np.ndarray) -> np.ndarray:
    """``lik`` unchanged, or ValueError when a model's likelihood is negative or not finite (a bug in the model)."""
    if not np.all(np.isfinite(lik)) or bool(np.any(lik < 0)):
        raise ValueError(f"{model.name}: observation likelihood returned negative or non-finite values")
    return lik


Proposals = Callable[[np.ndarray, np.random.Generator], "tuple[np.ndarray, np.ndarray] | None"]
"""A depletion hook: ``propose(states, rng)`` returns fresh candidate states (posterior states
already) with their likelihood of the evidence, or None when it has nothing that fits."""


def posterior(
    belief: ParticleBelief,
    states: np.ndarray,
    likelihood: np.ndarray,
    rng: np.random.Generator,
    config: FilterConfig,
    propose: Proposals | None = None,
) -> tuple[ParticleBelief, UpdateReport]:
    """The belief after the evidence: reweight, recover from depletion, resample on low ESS, reinvigorate.

    ``states`` are the particles after the prediction (row i moved from ``belief``'s row i) and
    ``likelihood`` their likelihood of the evidence. When every particle contradicts it,
    ``propose`` supplies fresh candidates (any number, weighted by their own likelihood); when it
    has none either, the evidence is discarded and the predicted particles keep their weights.
    After a resampling, ``config.reinvigorate_fraction`` of the particles are replaced by proposals.
    """
    weights = belief.weights * likelihood
    total = float(weights.sum())
    evidence = total
    reinvigorated = 0
    discarded = False
    depleted = not total > 0.0
    if depleted:
        fresh = None if propose is None else propose(states, rng)
        if fresh is None:
            weights, discarded = belief.weights.copy(), True
        else:
            states, weights = fresh
            reinvigorated = int(len(states))
        total = float(weights.sum())
    ancestors = belief.ancestors
    if reinvigorated and ancestors is not None:
        ancestors = np.full(len(states), -1, dtype=np.int64)
    result = ParticleBelief(states, weights / total, ancestors)
    ess = result.ess()
    collapsed = not depleted and not discarded and ess < config.collapse_ess * result.n
    # Recovery may bring a different number of candidates: resample back to the belief's size.
    resampled = collapsed or ess < config.resample_threshold * result.n or result.n != belief.n
    if resampled:
        result = systematic_resample(result, rng, belief.n)
        refresh = config.collapse_refresh if collapsed else config.reinvigorate_fraction
        if refresh > 0.0 and propose is not None:
            result, extra = _mix_in(result, refresh, propose, rng)
            reinvigorated += extra
    return result, UpdateReport(ess, evidence, resampled, depleted, collapsed, reinvigorated, discarded)


def _mix_in(
    belief: ParticleBelief, fraction: float, propose: Proposals, rng: np.random.Generator
) -> tuple[ParticleBelief, int]:
    """Replace a random ``fraction`` of equally weighted particles by proposals that fit the evidence.

    Proposals are drawn in proportion to their likelihood of the latest evidence, so the fresh
    particles never contradict it; with no fitting proposal nothing changes.
    """
    k = int(round(fraction * belief.n))
    if k == 0:
        return belief, 0
    proposals = propose(belief.states, rng)
    if proposals is None:
        return belief, 0
    fresh, lik = proposals
    picks = systematic_indices(lik / lik.sum(), rng.random(), k)
    states = belief.states.copy()
    replaced = rng.choice(belief.n, size=k, replace=False)
    states[replaced] = fresh[picks]
    ancestors = None if belief.ancestors is None else belief.ancestors.copy()
    if ancestors is not None:
        ancestors[replaced] = -1
    return ParticleBelief(states, belief.weights, ancestors), k


class BootstrapFilter:
    """Predict, reweight, resample on low effective sample size, recover from depletion (:func:`posterior`)."""

    def __init__(self, model: GenerativeModel, config: FilterConfig | None = None) -> None:
        self.model = model
        self.config = config or FilterConfig()

    def update(
        self, belief: ParticleBelief, action: int, observation: int, rng: np.random.Generator
    ) -> tuple[ParticleBelief, UpdateReport]:
        """The posterior after taking ``action`` and receiving ``observation``."""
        model = self.model
        next_states = predict(model, belief, action, rng)
        lik = checked_likelihood(model, model.likelihood(belief.states, action, next_states, observation))

        def propose(states: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
            # The hook's candidates are posterior states already, so they are scored as if they
            # had just made the transition (s = s'), which is what the hook promises.
            fresh = model.reinvigorate(states, action, observation, rng)
            if fresh is None or len(fresh) == 0:
                return None
            fresh = np.ascontiguousarray(fresh, dtype=np.float64)
            fresh_lik = model.likelihood(fresh, action, fresh, observation)
            total = float(fresh_lik.sum())
            return (fresh, fresh_lik) if np.isfinite(total) and total > 0.0 else None

        return posterior(belief, next_states, lik, rng, self.config, propose)
