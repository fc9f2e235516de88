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

from dataclasses import dataclass

import numpy as np
from numba import njit

from harps.core.errors import BeliefError, SettingError
from harps.core.pomdp.generative import GenerativeModel


@dataclass(frozen=True)
class ParticleBelief:
    """Weighted particles: ``states`` (n, d) float64 and ``weights`` (n,) summing to 1."""

    states: np.ndarray
    """One state per row."""
    weights: np.ndarray
    """Normalised, non-negative weights."""

    def __post_init__(self) -> None:
        if self.states.ndim != 2 or self.states.shape[0] == 0:
            raise BeliefError(f"a belief needs at least one particle, shape (n, d); got {self.states.shape}")
        if self.weights.shape != (self.states.shape[0],):
            raise BeliefError(f"weights of shape {self.weights.shape} do not match {self.states.shape[0]} particles")
        total = float(self.weights.sum())
        if not np.isfinite(total) or abs(total - 1.0) > 1e-6 or bool(np.any(self.weights < 0)):
            raise BeliefError(f"weights must be non-negative and sum to 1 (sum {total})")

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
        return self.weights @ self.states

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
    reinvigorated: int
    """Number of particles that came from the reinvigoration hook."""
    observation_discarded: bool
    """True when nothing could explain the observation and it was ignored."""


@njit(cache=True, nogil=True)
def systematic_indices(weights, u0, count):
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
    return ParticleBelief(np.ascontiguousarray(belief.states[idx]), np.full(n, 1.0 / n))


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
    lik = model.likelihood(states, action, next_states, observation)
    if not np.all(np.isfinite(lik)) or bool(np.any(lik < 0)):
        raise ValueError(f"{model.name}: observation likelihood returned negative or non-finite values")
    new = weights * lik
    return new, float(new.sum())


class BootstrapFilter:
    """Predict, reweight, resample on low effective sample size, recover from depletion."""

    def __init__(self, model: GenerativeModel, config: FilterConfig | None = None) -> None:
        self.model = model
        self.config = config or FilterConfig()
        if not 0.0 <= self.config.resample_threshold <= 1.0:
            raise SettingError(f"resample_threshold must lie in [0, 1], got {self.config.resample_threshold}")
        if not 0.0 <= self.config.reinvigorate_fraction < 1.0:
            raise SettingError(f"reinvigorate_fraction must lie in [0, 1), got {self.config.reinvigorate_fraction}")

    def update(
        self, belief: ParticleBelief, action: int, observation: int, rng: np.random.Generator
    ) -> tuple[ParticleBelief, UpdateReport]:
        """The posterior after taking ``action`` and receiving ``observation``."""
        model = self.model
        next_states = predict(model, belief, action, rng)
        weights, total = reweight(model, belief.states, action, next_states, observation, belief.weights)
        evidence = total
        reinvigorated = 0
        discarded = False
        depleted = total <= 0.0
        if depleted:
            next_states, weights, reinvigorated = self._recover(next_states, action, observation, rng)
            discarded = reinvigorated == 0
            if discarded:
                weights = belief.weights.copy()
            total = float(weights.sum())
        posterior = ParticleBelief(next_states, weights / total)
        ess = posterior.ess()
        # Recovery may bring a different number of candidates: resample back to the belief's size.
        resampled = ess < self.config.resample_threshold * posterior.n or posterior.n != belief.n
        if resampled:
            posterior = systematic_resample(posterior, rng, belief.n)
            if self.config.reinvigorate_fraction > 0.0:
                posterior, extra = self._mix_in(posterior, action, observation, rng)
                reinvigorated += extra
        return posterior, UpdateReport(
            ess=ess,
            evidence=evidence,
            resampled=resampled,
            depleted=depleted,
            reinvigorated=reinvigorated,
            observation_discarded=discarded,
        )

    def _proposals(
        self, states: np.ndarray, action: int, observation: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The hook's candidates with their likelihood of ``observation``; None when none fits.

        The candidates are posterior states already, so they are scored as if they had just
        made the transition (s = s'), which is what the hook promises.
        """
        fresh = self.model.reinvigorate(states, action, observation, rng)
        if fresh is None or len(fresh) == 0:
            return None
        fresh = np.ascontiguousarray(fresh, dtype=np.float64)
        lik = self.model.likelihood(fresh, action, fresh, observation)
        total = float(lik.sum())
        if not np.isfinite(total) or total <= 0.0:
            return None
        return fresh, lik

    def _recover(
        self, predicted: np.ndarray, action: int, observation: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Candidates from the hook, weighted by the observation; (predicted, zeros, 0) if none fit."""
        proposals = self._proposals(predicted, action, observation, rng)
        if proposals is None:
            return predicted, np.zeros(len(predicted)), 0
        fresh, lik = proposals
        return fresh, lik, int(len(fresh))

    def _mix_in(
        self, belief: ParticleBelief, action: int, observation: int, rng: np.random.Generator
    ) -> tuple[ParticleBelief, int]:
        """Replace a random fraction of equally weighted particles by proposals that fit the observation.

        Proposals are drawn in proportion to their likelihood of the latest observation, so
        the fresh particles never contradict it; with no fitting proposal nothing changes.
        """
        k = int(round(self.config.reinvigorate_fraction * belief.n))
        if k == 0:
            return belief, 0
        proposals = self._proposals(belief.states, action, observation, rng)
        if proposals is None:
            return belief, 0
        fresh, lik = proposals
        picks = systematic_indices(lik / lik.sum(), rng.random(), k)
        states = belief.states.copy()
        states[rng.choice(belief.n, size=k, replace=False)] = fresh[picks]
        return ParticleBelief(states, belief.weights), k
