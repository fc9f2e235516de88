"""Whole episodes of a generic POMDP: the true world, the filter and the planner in a loop.

Used by ``harps bench`` and the validation tests on Tiger and RockSample. (The HARPS mission
loop, with its human and predictive planning, is :mod:`harps.core.mission.session`.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from harps.core.pomdp.belief import BootstrapFilter, ParticleBelief
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.pomcp import POMCP, SearchInfo
from harps.core.pomdp.seeding import spawn_streams


@dataclass(frozen=True)
class DecisionRecord:
    """One decision of an episode, with the belief it was taken from."""

    action: int
    """The action taken."""
    observation: int
    """What the world returned."""
    reward: float
    """The reward received."""
    info: SearchInfo
    """The planner's figures."""
    belief_mean: np.ndarray
    """Weighted mean of the belief at decision time."""


@dataclass(frozen=True)
class EpisodeResult:
    """The outcome and timings of one episode."""

    discounted_return: float
    """Sum of gamma ** t(k) * reward_k, t(k) the time when decision k was taken."""
    total_reward: float
    """Undiscounted sum of rewards."""
    terminated: bool
    """True when the episode reached a terminal state (not the step cap)."""
    decisions: list[DecisionRecord]
    """Every decision in order."""
    update_s: list[float]
    """Wall-clock seconds of each belief update."""


def run_episode(
    model: GenerativeModel,
    planner: POMCP,
    *,
    seed: int,
    particles: int = 10_000,
    max_steps: int = 100,
    belief_filter: BootstrapFilter | None = None,
    keep_beliefs: bool = False,
) -> EpisodeResult:
    """Play one episode from a fresh initial state and belief; everything random derives from ``seed``."""
    rngs = spawn_streams(seed)
    filt = belief_filter or BootstrapFilter(model)
    state = model.sample_initial(1, rngs["world"])[0]
    belief = ParticleBelief.from_model(model, particles, rngs["filter"])
    discounted = 0.0
    total = 0.0
    discount = 1.0
    decisions: list[DecisionRecord] = []
    updates: list[float] = []
    terminated = False
    planner.reset()
    for _ in range(max_steps):
        action, info = planner.plan(belief, rngs["planner"])
        mean = belief.mean() if keep_beliefs else np.empty(0)
        step = model.step(state, action, rngs["world"])
        discounted += discount * step.reward
        total += step.reward
        discount *= model.discount**step.duration
        decisions.append(DecisionRecord(action, step.observation, step.reward, info, mean))
        if step.terminal:
            terminated = True
            break
        t0 = time.perf_counter()
        belief, _report = filt.update(belief, action, step.observation, rngs["filter"])
        updates.append(time.perf_counter() - t0)
        planner.advance(action, step.observation)
        state = step.next_state
    return EpisodeResult(discounted, total, terminated, decisions, updates)
