"""The robot's decisions during a mission (paper Algorithm 2): act at once from the plan made for
the observation that came, or plan now; then plan the next decision while the action flies."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from harps.core.domain.model import HarpsModel
from harps.core.domain.predictive import DecisionMaker, Forecast, Plan
from harps.core.mission.events import Decision
from harps.core.mission.policies import Baseline
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import SearchInfo

TOP_ACTIONS = 5
"""Ranked actions a decision event lists (why the robot does what it does)."""


class Search(NamedTuple):
    """The effort of one planning step: a plan made now, or a whole forecast."""

    simulations: int
    model_steps: int
    seconds: float
    """Wall-clock seconds."""


class Decisions:
    """The plans of one mission, made with one :class:`~harps.core.domain.predictive.DecisionMaker`,
    or by a baseline policy (:mod:`harps.core.mission.policies`), which plans nothing ahead."""

    def __init__(self, maker: DecisionMaker, rng: np.random.Generator, baseline: Baseline | None = None) -> None:
        self.maker = maker
        self.rng = rng
        self.baseline = baseline
        self.forecast: Forecast | None = None
        """The plans made during the action under way (or the last one)."""
        self.observation: int | None = None
        """The observation the last action ended with, once it has."""
        self.searches: list[Search] = []
        """Every planning step of the mission, in order (for ``harps bench``)."""

    def next_plan(self, model: HarpsModel, belief: ParticleBelief, codebook_version: int, node: int) -> Plan:
        """The plan to act on now at ``node``: the baseline's move; or the forecast's plan for the
        observation that came, else a new search."""
        if self.baseline is not None:
            action = model.flight_to(node, self.baseline.choose(model, belief, node))
            return Plan(action, SearchInfo.unsearched(action, model.n_actions), model, self.baseline.name)
        plan = None
        if self.forecast is not None and self.observation is not None:
            plan = self.forecast.plan_for(self.observation, codebook_version)
        if plan is None:
            plan = self.maker.plan_now(model, belief, self.rng)
            info = plan.info
            self.searches.append(Search(int(info.simulations), int(info.model_steps), float(info.elapsed_s)))
        return plan

    def plan_ahead(self, plan: Plan, belief: ParticleBelief) -> None:
        """While ``plan``'s action flies, plan the decision after it (a baseline plans nothing ahead)."""
        if self.baseline is not None:
            return
        self.forecast = self.maker.forecast(plan.model, belief, plan.action, self.rng)
        f = self.forecast
        self.searches.append(Search(int(f.simulations), int(f.model_steps), float(f.elapsed_s)))

    def observed(self, observation: int) -> None:
        """The action ended with ``observation``."""
        self.observation = int(observation)


def decision_event(t: float, index: int, node: int, plan: Plan, codebook_version: int) -> Decision:
    """The log's record of a decision: the action, the search behind it and its best alternatives."""
    model, info = plan.model, plan.info
    parts = model.parts(plan.action, node)
    top = [f"{model.describe(a, node)}: {v:.1f} ({n})" for a, n, v in info.ranked_actions()[:TOP_ACTIONS]]
    return Decision(
        t,
        index,
        node,
        parts.destination,
        -1 if parts.question_id is None else int(parts.question_id),
        "" if parts.question is None else parts.question.render(),
        plan.source,
        int(info.simulations),
        float(info.elapsed_s),
        int(info.tree_depth),
        float(info.values[plan.action]) if info.simulations else 0.0,  # no search, no value estimate
        top,
        [int(q) for q in model.offered],
        codebook_version,
    )
