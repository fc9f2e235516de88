"""Deciding the next action while the current one executes (paper IV-C): predictive and blind.

While action k flies, the robot cannot know the observation its end brings. Predictive tree
planning forecasts it: the belief is pushed through action k with the generative model once,
and for every observation o the forecast belief is that prediction weighted by p(o | s, a, s').
Each forecast with p(o | b, a) above a threshold gets its own search, with a share of the
simulation budget in proportion to p(o | b, a). When the real observation arrives the robot acts
at once from the matching plan. The blind baseline plans once, on the dynamics-only prediction
(every weight unchanged), and takes that plan whatever the observation.

Budgets are counted in simulations, so a batch trial is deterministic for its seed. The live
console plans anytime instead (an :class:`Allowance`): the forecast runs in a thread of its own
for the wall-clock time the action takes, each observation's search until its share of that
time is spent (:data:`TIME_SHARE_POWER`), never below its share of the simulation budget. Each search also chooses the
questions to offer from its own forecast belief (top-K by information gain), so a plan carries
the model version its action belongs to.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from harps.core.domain.dynamics import DRONE_NODE
from harps.core.domain.model import HarpsModel, target_moments
from harps.core.errors import SettingError
from harps.core.planning.questions import select_questions
from harps.core.planning.tie_breaks import centroid_preference, sighting_preference
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import POMCP, PlannerConfig, SearchInfo

PlanSource = Literal["search", "predicted", "blind", "random", "heuristic", "clairvoyant"]
PlannerKind = Literal["predictive", "blind", "replan"]
"""How the next decision is planned: during the action, per forecast observation ("predictive",
the paper's) or on the dynamics alone ("blind"); or when the action has ended, from the belief
its observation updated, with the whole budget ("replan"). A forecast splits its budget over the
likely observations, so the plan acted on after a rare one (a sighting) has the fewest
simulations; re-planning gives every decision the whole budget, at the cost of planning while
the drone waits at the intersection, which the simulated clock does not charge (decision record 001)."""
TieBreak = Literal["centroid", "sighting"]
"""A rule for the ties a root sweep's paired returns cannot resolve (see :class:`DecisionMaker`)."""
TieBreakName = Literal["none", "centroid", "sighting"]
"""A tie-break setting as sessions and the command line name it ("none": the highest mean return)."""
TIE_BREAKS: tuple[str, ...] = get_args(TieBreakName)
PLANNERS: tuple[str, ...] = ("predictive", "blind", "replan")
"""Every :data:`PlannerKind`, in the order the command line lists them."""
LIVE_PLANNER: PlannerKind = "predictive"
"""The live console's planner: it plans the next decision while the action flies, for as long as
the action takes on the wall clock, so the plan acted on has many times the batch budget
whatever the observation (batch trials re-plan instead: see :data:`PlannerKind` and decision
record 001)."""

HARPS_SEARCH = PlannerConfig(
    simulations=2000, exploration=100.0, max_depth=20, reuse_tree=False, root_sweep=True, tree_depth=1
)
"""The robot's search settings unless told otherwise. 2000 simulations per decision (split over
the forecast observations when predictive), as more search bought no captures and less may cost
some (decision record 004); depth 20 actions, about 200 simulated seconds, where the per-second
discount 0.99 has fallen to 0.13; an exploration constant on the capture reward's scale (it
picks the question under a move); no kept tree, because every search starts from a forecast
belief that a kept subtree was not grown for.

Root sweeps over the moves and a tree one action deep: every particle drawn is simulated once
under every move, each meeting the same future target (common random numbers, see the model's
exogenous hook), and continued by the rollout: with the moves' values close, that compares them
on the same futures and captured more than a full tree (decision record 002). A concentrated
belief is searched deeper instead (:class:`CloseSearch`)."""


@dataclass(frozen=True)
class CloseSearch:
    """How the robot searches once its belief is concentrated (after a sighting, or a telling answer):
    a deeper tree with a larger budget.

    With the belief spread over the map, the moves' values are close and a one-action tree with
    greedy rollouts is as good as deeper planning. Once the target is nearly located, what matters
    is heading it off through its next turns, which a tree several actions deep can plan and a
    rollout that chases the simulated target cannot. It is on by default because it costs little,
    the belief being concentrated in few decisions (decision record 005).
    """

    spread_m: float = 150.0
    """Search this way when the belief's spread (:func:`target_spread`) is at most this many metres."""
    tree_depth: int = 3
    """The tree's depth in actions (below it, the rollout); a search configured deeper keeps its depth."""
    budget_factor: float = 3.0
    """Simulations as a multiple of the decision's budget, and of the live console's cap (the belief
    is concentrated for a small share of a trial's decisions, so a trial costs far less than this
    factor more)."""

    def __post_init__(self) -> None:
        if not self.spread_m > 0:
            raise SettingError(f"close search: spread_m must be positive, got {self.spread_m}")
        if self.tree_depth < 1:
            raise SettingError(f"close search: tree_depth must be at least 1, got {self.tree_depth}")
        if not self.budget_factor >= 1.0:
            raise SettingError(f"close search: budget_factor must be at least 1, got {self.budget_factor}")

    def applies(self, belief: ParticleBelief) -> bool:
        """Whether ``belief`` is concentrated enough for this search (its spread at most ``spread_m``)."""
        return target_spread(belief) <= self.spread_m


def target_spread(belief: ParticleBelief) -> float:
    """The belief's spread in metres: the weighted RMS distance of its targets from their mean (the
    square root of the trace of their position covariance: the ``spread_m`` the belief events log)."""
    _, cov = target_moments(belief)
    return float(np.sqrt(max(float(cov[0, 0] + cov[1, 1]), 0.0)))


TIME_SHARE_POWER = 2.0 / 3.0
"""An anytime forecast gives observation o's search a share of the time in proportion to
p(o | b, a) ** (2/3). If a search's error falls as 1 / sqrt(simulations), the expected error
sum_o p(o) / sqrt(n_o) over a fixed total is least at n_o proportional to p(o) ** (2/3): the
likely observation still gets most of the time, and a less likely one is not starved."""


def harps_search(**changes: Any) -> PlannerConfig:
    """:data:`HARPS_SEARCH` with some fields changed, e.g. ``harps_search(simulations=300)``."""
    return dataclasses.replace(HARPS_SEARCH, **changes)


@dataclass(frozen=True)
class Plan:
    """A decision: the action, the search behind it and the model (offered questions) it belongs to."""

    action: int
    """Index into ``model``'s actions."""
    info: SearchInfo
    """The search's figures."""
    model: HarpsModel
    """The model version the action was chosen in."""
    source: PlanSource
    """"search" (planned now), "predicted" or "blind" (planned during the previous action)."""
    observation: int | None = None
    """The observation a predicted plan was made for."""
    probability: float = 1.0
    """p(observation | belief, action) of a predicted plan's forecast."""
    forecast_simulations: int | None = None
    """Simulations of the whole forecast a predicted or blind plan is part of (every observation's
    search); None for a plan made now."""


@dataclass(frozen=True)
class Forecast:
    """The plans made during one action, and the codebook they assume."""

    codebook_version: int
    """Plans are void once the codebook changes (a sketch arrived during the action)."""
    plans: dict[int | None, Plan]
    """Predictive: one plan per forecast observation; blind: one plan under the key None."""
    simulations: int
    """Simulations spent on the forecast."""
    elapsed_s: float = 0.0
    """Wall-clock seconds of its searches."""
    model_steps: int = 0
    """Generative steps its searches took."""

    def plan_for(self, observation: int, codebook_version: int) -> Plan | None:
        """The plan to act on after ``observation``, or None when there is none (plan now instead)."""
        if codebook_version != self.codebook_version:
            return None
        if None in self.plans:
            return self.plans[None]
        return self.plans.get(int(observation))


@dataclass(frozen=True)
class Allowance:
    """Wall-clock time to plan the next decision in (anytime planning, the live console).

    The simulation budget stays the floor of every search; the time and ``cap`` bound it above.
    """

    seconds: float
    """Wall-clock seconds for the whole forecast (every observation's search)."""
    cap: int | None = None
    """At most this many simulations per search (the decision's; times the close search's
    ``budget_factor`` on a concentrated belief); None for no cap."""
    stop: threading.Event = field(default_factory=threading.Event)
    """Set to end the forecast early (the action ended sooner): each search stops at its floor."""


def offer_questions(model: HarpsModel, belief: ParticleBelief, withheld: frozenset[int] = frozenset()) -> HarpsModel:
    """``model`` offering the top-K questions for ``belief`` but the ``withheld`` ones (the same
    object when they are unchanged)."""
    if model.top_k == 0:
        return model
    offered = select_questions(model, belief, withheld=withheld)
    return model if offered == model.offered else model.with_offered(offered)


def _surviving(
    model: HarpsModel, belief: ParticleBelief, action: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(states, their successors, renormalised weights) of the particles whose simulated flight
    through ``action`` does not end the trial (a capture, or the flight time): if the real trial
    goes on, those did not happen. None when every particle ends it."""
    prediction = model.predict(belief.states, action, rng)
    going_on = ~prediction.terminal
    if not np.any(going_on):
        return None
    weights = belief.weights[going_on]
    if not weights.sum() > 0.0:  # only weightless particles go on: the belief expects the trial to end
        return None
    return (
        np.ascontiguousarray(belief.states[going_on]),
        np.ascontiguousarray(prediction.next_states[going_on]),
        weights / weights.sum(),
    )


def forecast_beliefs(
    model: HarpsModel, belief: ParticleBelief, action: int, rng: np.random.Generator, min_probability: float
) -> list[tuple[int, float, ParticleBelief]]:
    """(observation, p(o | b, a), forecast belief) for each observation at least ``min_probability`` likely,
    over the particles that survive the action (see :func:`_surviving`). Most likely first."""
    surviving = _surviving(model, belief, action, rng)
    if surviving is None:
        return []
    states, after, weights = surviving
    out = []
    for o in range(len(model.observation_names)):
        w = weights * model.likelihood(states, action, after, o)
        p = float(w.sum())
        if p >= min_probability and p > 0.0:
            out.append((o, p, ParticleBelief(after, w / p)))
    out.sort(key=lambda item: -item[1])
    return out


def blind_belief(
    model: HarpsModel, belief: ParticleBelief, action: int, rng: np.random.Generator
) -> ParticleBelief | None:
    """The dynamics-only prediction of ``belief`` through ``action`` (None if every particle ends the trial)."""
    surviving = _surviving(model, belief, action, rng)
    return None if surviving is None else ParticleBelief(surviving[1], surviving[2])


class DecisionMaker:
    """Plans now or forecasts during an action, with one POMCP configuration, and with ``close``
    (a :class:`CloseSearch`) a deeper one for a concentrated belief.

    ``kind`` is a :data:`PlannerKind`. Every search starts from a fresh tree: a forecast
    belief is not the belief a kept subtree was grown for.
    """

    def __init__(
        self,
        config: PlannerConfig,
        kind: PlannerKind = "predictive",
        min_branch_probability: float = 0.02,
        min_branch_simulations: int = 50,
        rollout: Any | None = None,
        default: Literal["heuristic"] | None = None,
        close: CloseSearch | None = None,
        tie_break: TieBreak | None = None,
    ) -> None:
        if kind not in PLANNERS:
            raise SettingError(f"planner kind must be one of {', '.join(PLANNERS)}, got {kind!r}")
        if not 0.0 <= min_branch_probability < 1.0:
            raise SettingError(f"min_branch_probability must lie in [0, 1), got {min_branch_probability}")
        self.config = config
        self.kind = kind
        self.min_branch_probability = min_branch_probability
        self.min_branch_simulations = max(1, int(min_branch_simulations))
        self.rollout = rollout
        """A rollout policy replacing the model's (see :class:`harps.core.pomdp.pomcp.POMCP`); None keeps it."""
        self.default = default
        """The move a search keeps unless it finds a better one (see ``PlannerConfig.default_z``):
        "heuristic", toward the belief's densest place (:meth:`HarpsModel.densest_move`); None: none."""
        self.close = close
        """How to search a concentrated belief (see :class:`CloseSearch`); None: ``config`` throughout."""
        if default is not None and tie_break is not None:
            raise SettingError("give a default move or a tie-break, not both")
        self.tie_break = tie_break
        """How a search chooses among the moves it cannot tell from the best (see
        :meth:`POMCP.plan`'s ``preference``): "sighting", the move whose flight would see the
        belief's target most (:func:`~harps.core.planning.tie_breaks.sighting_preference`); "centroid", the move ending
        nearest the belief's mean (:func:`~harps.core.planning.tie_breaks.centroid_preference`); None: by the highest
        mean return."""
        self._planner: POMCP | None = None
        self._close_planner: POMCP | None = None

    def copy(self, kind: PlannerKind | None = None) -> DecisionMaker:
        """A decision maker with the same settings (``kind`` replaced when given) and its own
        planners: a second, independent search of the same decisions."""
        return DecisionMaker(
            self.config,
            self.kind if kind is None else kind,
            self.min_branch_probability,
            self.min_branch_simulations,
            rollout=self.rollout,
            default=self.default,
            close=self.close,
            tie_break=self.tie_break,
        )

    @property
    def simulations(self) -> int:
        """The simulation budget per decision."""
        if self.config.simulations is None:
            raise SettingError("the HARPS planner counts its budget in simulations: set PlannerConfig.simulations")
        return int(self.config.simulations)

    def _search(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        rng: np.random.Generator,
        simulations: int,
        allowance: Allowance | None = None,
        until: float = 0.0,
        may_ask: bool = True,
        cancel: threading.Event | None = None,
        withheld: frozenset[int] = frozenset(),
    ) -> tuple[int, SearchInfo, HarpsModel]:
        """One search of ``simulations``; with an ``allowance``, of at least that many, until the
        ``perf_counter`` time ``until`` (or the allowance's stop), at most its cap. Without
        ``may_ask`` (a question is still open) the search compares the moves alone; with it, the
        questions offered are the top K but the ``withheld`` ids. Setting ``cancel`` (the trial is
        being stopped) ends a search of the simulation budget after its current batch, whatever
        its budget: what it decides no longer matters."""
        if may_ask:
            model = offer_questions(model, belief, withheld)
        elif model.offered:
            model = model.with_offered(())
        planner, close = self._planner_for(model, belief)
        cap = None if allowance is None else allowance.cap
        if close is not None:
            # The factor scales the floor and the console's cap alike: a deeper tree at the same
            # budget did worse than the one-action tree (decision records 002 and 005).
            simulations = int(round(simulations * close.budget_factor))
            cap = None if cap is None else int(round(cap * close.budget_factor))
        default = preference = None
        node = int(belief.states[0, DRONE_NODE])
        if self.default == "heuristic":
            default = model.heuristic_action(belief, node)
        elif self.tie_break == "centroid":
            preference = centroid_preference(model, belief, node)
        elif self.tie_break == "sighting":
            preference = sighting_preference(model, belief, node)
        if allowance is None:
            action, info = planner.plan(
                belief,
                rng,
                simulations=simulations,
                cancel=cancel,
                min_simulations=1,  # a cancelled search still returns a decision
                default_action=default,
                preference=preference,
            )
        else:
            action, info = planner.plan(
                belief,
                rng,
                simulations=cap,
                time_limit_s=max(until - time.perf_counter(), 1e-9),
                cancel=allowance.stop,
                min_simulations=simulations,
                default_action=default,
                preference=preference,
            )
        return action, info, model

    def close_search_for(self, belief: ParticleBelief) -> CloseSearch | None:
        """The close search when it is the one for ``belief`` (the belief is concentrated), else None."""
        return self.close if self.close is not None and self.close.applies(belief) else None

    def _planner_for(self, model: HarpsModel, belief: ParticleBelief) -> tuple[POMCP, CloseSearch | None]:
        """The planner for ``belief``, set to ``model``, and the close search when it is the one (the
        belief is concentrated)."""
        close = self.close_search_for(belief)
        planner = self._planner if close is None else self._close_planner
        if planner is not None:
            planner.set_model(model)
        elif close is None:
            self._planner = planner = POMCP(model, self.config, rollout=self.rollout)
        else:
            depth = self.config.tree_depth  # a search configured deeper (or unbounded) keeps its depth
            deeper = dataclasses.replace(
                self.config, tree_depth=None if depth is None else max(depth, close.tree_depth)
            )
            self._close_planner = planner = POMCP(model, deeper, rollout=self.rollout)
        return planner, close

    def plan_now(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        rng: np.random.Generator,
        may_ask: bool = True,
        cancel: threading.Event | None = None,
        withheld: frozenset[int] = frozenset(),
    ) -> Plan:
        """Search from the current belief with the whole budget (asking nothing without ``may_ask``,
        none of the ``withheld`` questions with it), or until ``cancel`` is set."""
        action, info, chosen = self._search(
            model, belief, rng, self.simulations, may_ask=may_ask, cancel=cancel, withheld=withheld
        )
        return Plan(action, info, chosen, "search")

    def forecast(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        action: int,
        rng: np.random.Generator,
        allowance: Allowance | None = None,
        cancel: threading.Event | None = None,
        withheld: frozenset[int] = frozenset(),
    ) -> Forecast:
        """Plans for the decision after ``action``, made while it executes: with the simulation
        budget (each observation's search a share in proportion to p(o | b, a)), or anytime within
        an ``allowance`` (each search until its share of the time, see :data:`TIME_SHARE_POWER`,
        is spent, and never below its share of the budget). ``cancel`` ends the simulation
        budget's searches early, as in :meth:`plan_now`; no search offers a ``withheld`` question."""
        version = model.codebook.version
        if self.kind == "replan":  # no plan ahead: the decision is searched once its observation is in
            return Forecast(version, {}, 0)
        start = time.perf_counter()
        seconds = 0.0 if allowance is None else max(0.0, allowance.seconds)
        if self.kind == "blind":
            predicted = blind_belief(model, belief, action, rng)
            if predicted is None:
                return Forecast(version, {}, 0)
            a, info, chosen = self._search(
                model, predicted, rng, self.simulations, allowance, start + seconds, cancel=cancel, withheld=withheld
            )
            plan = Plan(a, info, chosen, "blind", forecast_simulations=info.simulations)
            return Forecast(version, {None: plan}, info.simulations, info.elapsed_s, info.model_steps)
        branches = forecast_beliefs(model, belief, action, rng, self.min_branch_probability)
        total = sum(p for _, p, _ in branches)
        weight = sum(p**TIME_SHARE_POWER for _, p, _ in branches)
        plans: dict[int | None, Plan] = {}
        spent = steps = 0
        elapsed = 0.0
        share = 0.0
        for o, p, predicted in branches:
            budget = max(self.min_branch_simulations, int(round(self.simulations * p / total)))
            share += p**TIME_SHARE_POWER / weight  # a search that ends early (its cap) leaves its time to the next
            a, info, chosen = self._search(
                model, predicted, rng, budget, allowance, start + seconds * share, cancel=cancel, withheld=withheld
            )
            plans[o] = Plan(a, info, chosen, "predicted", observation=o, probability=p)
            spent += info.simulations
            steps += info.model_steps
            elapsed += info.elapsed_s
        plans = {o: dataclasses.replace(plan, forecast_simulations=spent) for o, plan in plans.items()}
        return Forecast(version, plans, spent, elapsed, steps)
