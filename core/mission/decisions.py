"""The robot's decisions during a mission (paper Algorithm 2): act at once from the plan made for
the observation that came, or plan now; then plan the next decision while the action flies."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from harps.core.domain.model import HarpsModel
from harps.core.mission.events import Decision
from harps.core.mission.policies import Baseline
from harps.core.planning.decision_maker import Allowance, DecisionMaker, Forecast, Plan, PlanSource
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


@dataclass(frozen=True)
class Anytime:
    """Plan ahead for as long as the action takes in wall-clock time (the live console).

    The forecast then runs in a thread of its own while the clock steps the flight; the
    simulation budget is every search's floor, so a short action costs no quality. Batch trials
    and scripts never use this: their budgets are simulations, which keeps them deterministic.
    """

    wall_seconds_per_second: Callable[[], float]
    """Wall-clock seconds one simulated second takes now (1 / clock speed)."""
    margin_s: float = 0.5
    """Planning ends this much before the action does, so the next decision never waits for it."""
    cap: int | None = None
    """At most this many simulations per decision (scaled like the budget by the close search on a
    concentrated belief, see :class:`~harps.core.planning.decision_maker.CloseSearch`); None for no cap."""

    def seconds_for(self, action_s: float) -> float:
        """Wall-clock seconds to plan during an action of ``action_s`` simulated seconds."""
        return max(0.0, action_s * self.wall_seconds_per_second() - self.margin_s)


class _Ahead:
    """A forecast being made in its own thread; :meth:`result` stops it at its floor and waits."""

    def __init__(self, work: Callable[[Allowance], Forecast], allowance: Allowance) -> None:
        self.allowance = allowance
        self._forecast: Forecast | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(work,), name="harps-plan-ahead", daemon=True)
        self._thread.start()

    def _run(self, work: Callable[[Allowance], Forecast]) -> None:
        try:
            self._forecast = work(self.allowance)
        except BaseException as exc:  # handed to the session's thread by result()
            self._error = exc

    def finish(self) -> None:
        """Tell the searches still running to end at their floors, and wait for them."""
        self.allowance.stop.set()
        self._thread.join()

    def result(self) -> Forecast:
        """The forecast, once finished; the thread's error raises here."""
        self.finish()
        if self._error is not None:
            raise self._error
        assert self._forecast is not None
        return self._forecast


class Decisions:
    """The plans of one mission, made with one :class:`~harps.core.planning.decision_maker.DecisionMaker`,
    or by a baseline policy (:mod:`harps.core.mission.policies`), which plans nothing ahead."""

    def __init__(
        self,
        maker: DecisionMaker,
        rng: np.random.Generator,
        baseline: Baseline | None = None,
        anytime: Anytime | None = None,
        standby: Callable[[], bool] | None = None,
        cancel: threading.Event | None = None,
    ) -> None:
        self.maker = maker
        self.cancel = cancel
        """Set when the mission is being stopped: a search of the simulation budget ends after its
        current batch (at least one simulation), and its decision is taken and logged as usual."""
        self.rng = rng
        self.baseline = baseline
        self.standby = standby
        """While this returns True the planner is not ready (still compiling, see
        :mod:`harps.core.mission.warmup`) and the belief heuristic decides; None: always ready."""
        self.anytime = anytime
        """Plan ahead in wall-clock time (see :class:`Anytime`); None plans with the simulation budget."""
        self._ahead: _Ahead | None = None
        self._stale = False
        """Information came since the forecast began (an answer after its action): do not act on it."""
        self.forecast: Forecast | None = None
        """The plans made during the action under way (or the last one)."""
        self.observation: int | None = None
        """The observation the last action ended with, once it has."""
        self.searches: list[Search] = []
        """Every planning step of the mission, in order (for ``harps bench``)."""

    def next_plan(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        codebook_version: int,
        node: int,
        may_ask: bool = True,
        withheld: frozenset[int] = frozenset(),
    ) -> Plan:
        """The plan to act on now at ``node``: the baseline's move; or the forecast's plan for the
        observation that came, unless it offers one of the ``withheld`` question ids (a statement
        came during the action); else a new search, offering none of them (of the moves alone
        without ``may_ask``: a question is still open; a forecast's plan may still ask, and the
        session drops it)."""
        if self.baseline is not None:
            return _unsearched(
                model, model.flight_to(node, self.baseline.choose(model, belief, node)), self.baseline.name
            )
        if self.standby is not None:
            if self.standby():
                return _unsearched(model, model.heuristic_action(belief, node), "heuristic")
            self.standby = None  # ready: it stays ready
        plan = None
        self._collect()
        if self.forecast is not None and self.observation is not None and not self._stale:
            plan = self.forecast.plan_for(self.observation, codebook_version)
            if plan is not None and withheld.intersection(plan.model.offered):
                plan = None  # made before a statement it could not foresee
        if plan is None:
            plan = self.maker.plan_now(model, belief, self.rng, may_ask, self.cancel, withheld)
            info = plan.info
            self.searches.append(Search(int(info.simulations), int(info.model_steps), float(info.elapsed_s)))
        return plan

    def plan_ahead(
        self, plan: Plan, belief: ParticleBelief, action_s: float, withheld: frozenset[int] = frozenset()
    ) -> None:
        """While ``plan``'s action (``action_s`` simulated seconds long) flies, plan the decision
        after it, offering none of the ``withheld`` question ids: now, with the simulation budget,
        or in a thread for the action's wall-clock time (see :class:`Anytime`). A baseline plans
        nothing ahead."""
        self.forecast = None
        self._stale = False  # a forecast from the belief as it is now
        if self.baseline is not None or self.standby is not None:  # nothing ahead until the planner is ready
            return
        maker, model, action, rng = self.maker, plan.model, plan.action, self.rng
        if self.anytime is None:
            self._record(maker.forecast(model, belief, action, rng, cancel=self.cancel, withheld=withheld))
            return
        allowance = Allowance(self.anytime.seconds_for(action_s), self.anytime.cap)
        # The thread owns the planner, its stream and the model's search scratch until _collect:
        # the session touches none of them during a flight (its filter and fusing use neither).
        self._ahead = _Ahead(lambda a: maker.forecast(model, belief, action, rng, a, withheld=withheld), allowance)

    def _collect(self) -> None:
        """The forecast of a plan-ahead thread, once the action has ended."""
        if self._ahead is not None:
            ahead, self._ahead = self._ahead, None
            self._record(ahead.result())

    def _record(self, forecast: Forecast) -> None:
        self.forecast = f = forecast
        if f.simulations > 0:  # a forecast that searched nothing (re-planning makes none) is no planning step
            self.searches.append(Search(int(f.simulations), int(f.model_steps), float(f.elapsed_s)))

    def stop(self) -> None:
        """The trial is over: end a forecast still being made and wait for its thread."""
        if self._ahead is not None:
            ahead, self._ahead = self._ahead, None
            ahead.finish()  # a search error no longer matters: nothing will act on its plan

    def belief_changed(self) -> None:
        """Something the forecast could not foresee was fused (an answer that came after its
        action): the next decision is searched afresh rather than taken from the forecast."""
        self._stale = True

    def observed(self, observation: int) -> None:
        """The action ended with ``observation``."""
        self.observation = int(observation)


def _unsearched(model: HarpsModel, action: int, source: PlanSource) -> Plan:
    """A decision no search made (a baseline's, or the heuristic's while the planner compiles)."""
    return Plan(action, SearchInfo.unsearched(action, model.n_actions), model, source)


def _value(plan: Plan) -> float:
    """The search's value of the action taken: of the move's best tried variant when the action
    itself was not tried (a forecast's question dropped because one was still open); 0 without a search."""
    info = plan.info
    if not info.simulations:
        return 0.0
    value = float(info.values[plan.action])
    if np.isfinite(value):
        return value
    groups = plan.model.action_groups
    if groups is None:
        return 0.0
    tried = (groups == groups[plan.action]) & (info.visits > 0)
    return float(np.max(info.values[tried])) if np.any(tried) else 0.0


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
        _value(plan),
        top,
        [int(q) for q in model.offered],
        codebook_version,
        int(info.simulations if plan.forecast_simulations is None else plan.forecast_simulations),
    )
