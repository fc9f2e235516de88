"""The thin generative-model interface that the planner and the filter call.

A problem subclasses :class:`GenerativeModel`: it supplies its compiled functions (see
:mod:`harps.core.pomdp.compiled`) and a sampler for the initial state distribution. Everything else here
(single steps, batch prediction over particles, likelihoods, legal actions) is generic and
calls those same functions, so the planner's simulations and the filter's updates can never
disagree about the model.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from harps.core.pomdp.compiled import ModelKernels
from harps.core.pomdp.kernel import refcount_free
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


@refcount_free
def propagate(
    gen: Callable[..., Any],
    params: Any,
    states: np.ndarray,
    action: int,
    rng: np.random.Generator,
    next_states: np.ndarray,
    observations: np.ndarray,
    rewards: np.ndarray,
    terminal: np.ndarray,
    durations: np.ndarray,
) -> None:
    """Apply one generative step to every row of ``states`` (in place into the output arrays)."""
    for i in range(states.shape[0]):
        o, r, t, d = gen(params, states[i], action, rng, next_states[i])
        observations[i] = o
        rewards[i] = r
        terminal[i] = t
        durations[i] = d


@refcount_free
def likelihoods(
    obs_prob: Callable[..., Any],
    params: Any,
    states: np.ndarray,
    action: int,
    next_states: np.ndarray,
    obs: int,
    out: np.ndarray,
) -> None:
    """``out[i] = p(obs | states[i], action, next_states[i])``."""
    for i in range(states.shape[0]):
        out[i] = obs_prob(params, states[i], action, next_states[i], obs)


@njit(cache=CACHE_KERNELS, nogil=True)
def legal_mask(legal: Callable[..., Any], params: Any, state: np.ndarray, mask: np.ndarray) -> int:
    """Fill ``mask`` with the legal actions of ``state``; return their number."""
    count: int = legal(params, state, mask)
    return count


@dataclass(frozen=True)
class Step:
    """The outcome of one generative step from a single state."""

    next_state: np.ndarray
    """The successor state."""
    observation: int
    """The observation emitted."""
    reward: float
    """The reward for the action."""
    terminal: bool
    """True when the episode ends with this step."""
    duration: float
    """How long the action took (discounting is per unit of duration)."""


@dataclass(frozen=True)
class Prediction:
    """One generative step applied to many states at once (one row each)."""

    next_states: np.ndarray
    """The successor states, shape (n, state_dim)."""
    observations: np.ndarray
    """The observations each particle would have emitted, int64."""
    rewards: np.ndarray
    """The rewards, float64."""
    terminal: np.ndarray
    """Terminal flags, bool."""
    durations: np.ndarray
    """Action durations, float64."""


class GenerativeModel(ABC):
    """A POMDP given by its generative step, observation likelihood and legal actions.

    Subclasses set the class attributes below and implement :attr:`kernels` and
    :meth:`sample_initial`; they may override :meth:`reinvigorate` to propose fresh particles
    when the filter's belief is depleted.
    """

    name: str = "model"
    """Short name used in reports."""
    state_dim: int
    """Length of the float64 state vector."""
    n_actions: int
    """Number of actions; actions are the integers 0 .. n_actions - 1."""
    discount: float
    """Discount per unit of action duration (gamma ** duration between decisions)."""
    action_names: tuple[str, ...] = ()
    """Human-readable action names, index = action."""
    observation_names: tuple[str, ...] = ()
    """Human-readable observation names, index = observation."""
    reward_range: tuple[float, float] = (0.0, 1.0)
    """Smallest and largest single-step reward: a scale for the UCB exploration constant."""
    version: int = 0
    """Model version: a changed model (a new sketch, say) is a new object with a higher version."""
    action_groups: np.ndarray | None = None
    """Group of each action (length ``n_actions``), or None: every action its own group. Actions
    that share a group are variants of one choice (HARPS: one move, with or without a question);
    the planner chooses the group first (see ``PlannerConfig.root_sweep``)."""

    @property
    @abstractmethod
    def kernels(self) -> ModelKernels:
        """The compiled functions and parameters of this model."""

    @abstractmethod
    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` states from the initial state distribution, shape (n, state_dim)."""

    def reinvigorate(
        self, predicted: np.ndarray, action: int, observation: int, rng: np.random.Generator
    ) -> np.ndarray | None:
        """Propose fresh particles after the belief was depleted by ``observation``.

        ``predicted`` holds the particles after the dynamics step, before the observation
        removed them all. Return candidate states (any number of rows) or None when the model
        has nothing better than the prediction. The filter reweights the candidates by the
        observation, so they need not be consistent with it.
        """
        return None

    def action_name(self, action: int) -> str:
        """The readable name of ``action``."""
        if 0 <= action < len(self.action_names):
            return self.action_names[action]
        return f"action {action}"

    def observation_name(self, observation: int) -> str:
        """The readable name of ``observation``."""
        if 0 <= observation < len(self.observation_names):
            return self.observation_names[observation]
        return f"observation {observation}"

    def _as_states(self, states: np.ndarray) -> np.ndarray:
        arr = np.ascontiguousarray(states, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr.reshape(1, -1)
        if arr.ndim != 2 or arr.shape[1] != self.state_dim:
            raise ValueError(f"{self.name}: states must have shape (n, {self.state_dim}); got {np.shape(states)}")
        return arr

    def check_action(self, action: int) -> int:
        """``action`` as an int, or ValueError naming the valid range."""
        if not 0 <= int(action) < self.n_actions:
            raise ValueError(f"{self.name}: action {action} is out of range 0..{self.n_actions - 1}")
        return int(action)

    def predict(self, states: np.ndarray, action: int, rng: np.random.Generator) -> Prediction:
        """Apply ``action`` to every state (one row each) with the generative step."""
        arr = self._as_states(states)
        a = self.check_action(action)
        n = arr.shape[0]
        out = Prediction(
            next_states=arr.copy(),  # gen changes what moves (see harps.core.pomdp.compiled)
            observations=np.empty(n, dtype=np.int64),
            rewards=np.empty(n, dtype=np.float64),
            terminal=np.empty(n, dtype=np.bool_),
            durations=np.empty(n, dtype=np.float64),
        )
        k = self.kernels
        propagate(
            k.gen, k.params, arr, a, rng, out.next_states, out.observations, out.rewards, out.terminal, out.durations
        )
        return out

    def step(self, state: np.ndarray, action: int, rng: np.random.Generator) -> Step:
        """One generative step from a single state."""
        p = self.predict(state, action, rng)
        return Step(
            next_state=p.next_states[0],
            observation=int(p.observations[0]),
            reward=float(p.rewards[0]),
            terminal=bool(p.terminal[0]),
            duration=float(p.durations[0]),
        )

    def likelihood(self, states: np.ndarray, action: int, next_states: np.ndarray, observation: int) -> np.ndarray:
        """``p(observation | s, action, s')`` for each pair of rows of ``states`` and ``next_states``."""
        s = self._as_states(states)
        sp = self._as_states(next_states)
        if s.shape != sp.shape:
            raise ValueError(f"{self.name}: states {s.shape} and next states {sp.shape} differ in shape")
        out = np.empty(s.shape[0], dtype=np.float64)
        k = self.kernels
        likelihoods(k.obs_prob, k.params, s, self.check_action(action), sp, int(observation), out)
        return out

    def legal_actions(self, state: np.ndarray) -> np.ndarray:
        """The legal actions in ``state``, ascending."""
        s = self._as_states(state)[0]
        mask = np.zeros(self.n_actions, dtype=np.bool_)
        k = self.kernels
        legal_mask(k.legal, k.params, s, mask)
        return np.flatnonzero(mask)
