"""POMCP (Silver & Veness 2010) from a weighted particle belief.

``POMCP.plan(belief, rng)`` returns ``(action, SearchInfo)``. The search runs compiled (see
:mod:`harps.core.pomdp.pomcp_kernel`) in short batches; between batches the driver checks the wall-clock
deadline and the cancel event, and grows the tree arrays. A budget is a number of
simulations, a deadline, or both (whichever ends first), and may have a floor of simulations that
neither the deadline nor the cancel event cuts short (an anytime search that is never worse
than a fixed budget). Discounting is per unit of action
duration (semi-MDP): a step of duration d is discounted by ``gamma ** d``.

When no action can be chosen, ``plan`` raises a :class:`NoDecisionError` subclass saying why.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from harps.core.errors import (
    NoDecisionError,
    NoLegalActionError,
    NoSimulationError,
    SearchCancelledError,
    SettingError,
)
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.pomcp_kernel import (
    N_STATS,
    STAT_DEPTH,
    STAT_SIMS,
    STAT_STEPS,
    STAT_TREE_DEPTH,
    copy_subtree,
    find_child,
    release_exogenous,
    search,
)


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the POMCP planner."""

    simulations: int | None = 1000
    """Simulations per decision; None for no limit (then ``time_limit_s`` must be set)."""
    time_limit_s: float | None = None
    """Wall-clock budget per decision in seconds; None for no deadline."""
    exploration: float | None = None
    """UCB1 exploration constant c; None uses the model's single-step reward span."""
    max_depth: int = 90
    """Maximum number of actions in a simulation, tree and rollout together."""
    action_selection: Literal["value", "visits"] = "value"
    """Pick the root action of highest value, or the most visited one."""
    reuse_tree: bool = True
    """Keep the subtree below the action taken and the observation received for the next
    decision (Silver & Veness); the episode loop calls ``advance`` and ``reset``."""
    backup: Literal["mean", "max"] = "mean"
    """Value backup: "mean" (POMCP's Monte Carlo returns) or "max" (Bellman-style, see pomcp_kernel)."""
    batch_time_s: float = 0.005
    """Target duration of one compiled batch: the latency of the deadline and cancel checks."""
    tree_depth: int | None = None
    """Grow the tree at most this many actions deep (None: as deep as ``max_depth``); below it every
    simulation continues with the rollout policy. 1 is a rollout policy improvement over the moves."""
    root_sweep: bool = False
    """Simulate each root particle once under every group of root actions (the model's
    ``action_groups``; every action its own group without them), instead of letting UCB1 pick:
    the groups are then compared on the same particles, which separates close values far sooner."""
    default_z: float = 2.0
    """With a root sweep and a ``default_action`` given to :meth:`POMCP.plan`: keep the default's
    group unless another group's mean return, paired particle by particle with the default's, is
    higher by more than this many standard errors of the difference (a search that cannot tell
    the groups apart then keeps the default, rather than choosing by its own noise). With a
    ``preference`` instead: the groups whose mean return is below the best group's by at most this
    many paired standard errors are the ones the search cannot tell from the best, and the
    preferred of them is chosen."""

    def __post_init__(self) -> None:
        if self.simulations is None and self.time_limit_s is None:
            raise SettingError("planner: give a simulation budget, a time limit, or both")
        if self.simulations is not None and self.simulations < 1:
            raise SettingError(f"planner: simulations must be at least 1, got {self.simulations}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise SettingError(f"planner: time_limit_s must be positive, got {self.time_limit_s}")
        if self.max_depth < 1:
            raise SettingError(f"planner: max_depth must be at least 1, got {self.max_depth}")
        if self.exploration is not None and self.exploration < 0:
            raise SettingError(f"planner: exploration must be non-negative, got {self.exploration}")
        if self.action_selection not in ("value", "visits"):
            raise SettingError(f"planner: action_selection must be 'value' or 'visits', got {self.action_selection!r}")
        if self.backup not in ("mean", "max"):
            raise SettingError(f"planner: backup must be 'mean' or 'max', got {self.backup!r}")
        if self.root_sweep and self.action_selection == "visits":
            raise SettingError("planner: a root sweep visits every group equally: choose by value, not visits")
        if self.tree_depth is not None and self.tree_depth < 1:
            raise SettingError(f"planner: tree_depth must be at least 1, got {self.tree_depth}")
        if not self.batch_time_s > 0:
            raise SettingError(f"planner: batch_time_s must be positive, got {self.batch_time_s}")
        if not self.default_z >= 0:
            raise SettingError(f"planner: default_z must be non-negative, got {self.default_z}")


def paired_difference(returns: np.ndarray, a: int, b: int) -> tuple[float, float] | None:
    """Mean and standard error of column ``a`` minus column ``b`` over the rows where both are
    finite (a sweep's paired returns); None with fewer than two such rows."""
    both = np.isfinite(returns[:, a]) & np.isfinite(returns[:, b])
    n = int(both.sum())
    if n < 2:
        return None
    diff = returns[both, a] - returns[both, b]
    return float(diff.mean()), float(diff.std(ddof=1)) / float(np.sqrt(n))


def preferred_among_ties(returns: np.ndarray, scores: np.ndarray, z: float) -> int | None:
    """Of the columns of ``returns`` (paired returns: rows are particles, NaN where not simulated)
    whose mean is below the best column's by at most ``z`` paired standard errors, the one of the
    highest score; equal scores: the higher mean, then the lower index. Columns of non-finite
    score or with fewer than two returns take no part; None when none does."""
    tried = [g for g in range(returns.shape[1]) if np.isfinite(scores[g]) and np.isfinite(returns[:, g]).sum() >= 2]
    if not tried:
        return None
    means = {g: float(np.nanmean(returns[:, g])) for g in tried}
    best = max(tried, key=lambda g: (means[g], -g))
    tied = []
    for g in tried:
        gap = None if g == best else paired_difference(returns, best, g)
        if g == best or (gap is not None and (np.isinf(z) or gap[0] <= z * gap[1])):
            tied.append(g)
    return max(tied, key=lambda g: (float(scores[g]), means[g], -g))


@dataclass(frozen=True)
class SearchInfo:
    """What one search did: the figures behind a decision."""

    action: int
    """The chosen action."""
    simulations: int
    """Simulations run."""
    model_steps: int
    """Generative steps taken, tree and rollouts."""
    elapsed_s: float
    """Wall-clock time of the search."""
    tree_depth: int
    """Deepest tree level a simulation reached."""
    max_depth: int
    """Deepest step reached, rollouts included."""
    visits: np.ndarray
    """Visits per root action (0 for untried or illegal ones)."""
    values: np.ndarray
    """Mean discounted return per root action (NaN where never tried)."""
    stop_reason: Literal["simulations", "deadline", "cancelled"]
    """What ended the search."""
    reused_simulations: int
    """Simulations inherited at the root from the previous decision's tree."""
    tree_nodes: int
    """Belief nodes in the tree."""
    paired_returns: np.ndarray | None = None
    """With a root sweep and ``paired_returns=True`` given to :meth:`POMCP.plan`: one row per swept
    particle, one column per group of root actions (the model's ``action_groups``), each the
    discounted return of that particle's simulation under that group (NaN where the group was not
    legal for that particle, in the whole row of a particle with no legal action, and where the
    search ended mid-sweep). The groups' mean returns paired particle by particle:
    what a study of how well the search separates its moves needs. None otherwise."""

    @classmethod
    def unsearched(cls, action: int, n_actions: int) -> SearchInfo:
        """The figures of a decision made without a search (a baseline policy's)."""
        return cls(
            action,
            0,
            0,
            0.0,
            0,
            0,
            np.zeros(n_actions, dtype=np.int64),
            np.full(n_actions, np.nan),
            "simulations",
            0,
            0,
        )

    def ranked_actions(self) -> list[tuple[int, int, float]]:
        """(action, visits, value) of the tried root actions, best value first."""
        tried = np.flatnonzero(self.visits > 0)
        order = tried[np.argsort(-self.values[tried], kind="stable")]
        return [(int(a), int(self.visits[a]), float(self.values[a])) for a in order]


@dataclass
class _Tree:
    """Growable struct-of-arrays storage for the kernel's search tree."""

    n_actions: int
    capacity: int
    v_visits: np.ndarray = field(init=False)
    v_first_q: np.ndarray = field(init=False)
    v_obs: np.ndarray = field(init=False)
    v_sibling: np.ndarray = field(init=False)
    q_visits: np.ndarray = field(init=False)
    q_value: np.ndarray = field(init=False)
    q_child: np.ndarray = field(init=False)
    sizes: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        cap_v = max(self.capacity, 2)
        cap_q = cap_v * self.n_actions
        self.v_visits = np.zeros(cap_v, dtype=np.int64)
        self.v_first_q = np.full(cap_v, -1, dtype=np.int64)
        self.v_obs = np.zeros(cap_v, dtype=np.int64)
        self.v_sibling = np.full(cap_v, -1, dtype=np.int64)
        self.q_visits = np.zeros(cap_q, dtype=np.int64)
        self.q_value = np.zeros(cap_q, dtype=np.float64)
        self.q_child = np.full(cap_q, -1, dtype=np.int64)
        self.sizes = np.array([1, 0], dtype=np.int64)  # the root exists, unexpanded

    def grow(self) -> None:
        """Double the capacity, keeping the contents."""

        def bigger(arr: np.ndarray, fill: Any) -> np.ndarray:
            out = np.full(arr.shape[0] * 2, fill, dtype=arr.dtype)
            out[: arr.shape[0]] = arr
            return out

        self.v_visits = bigger(self.v_visits, 0)
        self.v_first_q = bigger(self.v_first_q, -1)
        self.v_obs = bigger(self.v_obs, 0)
        self.v_sibling = bigger(self.v_sibling, -1)
        self.q_visits = bigger(self.q_visits, 0)
        self.q_value = bigger(self.q_value, 0.0)
        self.q_child = bigger(self.q_child, -1)

    def subtree(self, root: int) -> _Tree:
        """A new tree holding the subtree below belief node ``root``, re-rooted at 0."""
        out = _Tree(self.n_actions, self.v_visits.shape[0])
        n_v, n_q = copy_subtree(
            self.v_visits, self.v_first_q, self.v_obs, self.v_sibling, self.q_visits, self.q_value, self.q_child,
            root, self.n_actions,
            out.v_visits, out.v_first_q, out.v_obs, out.v_sibling, out.q_visits, out.q_value, out.q_child,
        )  # fmt: skip
        out.sizes[:] = (n_v, n_q)
        return out

    def child(self, action: int, observation: int) -> int:
        """The root's child reached by ``action`` then ``observation``, or -1."""
        return int(find_child(self.v_first_q, self.v_obs, self.v_sibling, self.q_child, 0, action, observation))

    def root_statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """Visits and values of the root's actions (NaN values where untried)."""
        first = int(self.v_first_q[0])
        if first < 0:
            return np.zeros(self.n_actions, dtype=np.int64), np.full(self.n_actions, np.nan)
        visits = self.q_visits[first : first + self.n_actions].copy()
        values = np.where(visits > 0, self.q_value[first : first + self.n_actions], np.nan)
        return visits, values


class POMCP:
    """Online Monte Carlo tree search over a weighted particle belief.

    ``rollout`` and ``leaf_value`` replace the model's default rollout policy and leaf value
    estimate; they are numba functions with the signatures of :mod:`harps.core.pomdp.compiled`.

    With ``reuse_tree`` the planner keeps its tree between decisions: after acting, call
    :meth:`advance` with the action and the observation, and the next search starts from the
    matching subtree. A search not preceded by ``advance`` starts afresh. A planner with a
    kept tree serves one decision sequence; use one planner per concurrent search.
    """

    def __init__(
        self,
        model: GenerativeModel,
        config: PlannerConfig | None = None,
        *,
        rollout: Any | None = None,
        leaf_value: Any | None = None,
    ) -> None:
        self.config = config or PlannerConfig()
        self._rollout = rollout
        self._leaf_value = leaf_value
        self._searched: _Tree | None = None  # the last search's tree, until advance() or reset()
        self._kept: _Tree | None = None  # the subtree the next search continues
        self.set_model(model)

    @property
    def model(self) -> GenerativeModel:
        """The model the planner searches (replace it with :meth:`set_model`)."""
        return self._model

    def set_model(self, model: GenerativeModel) -> None:
        """Plan with a new model (version) from now on, discarding every statistic of the old one."""
        if not 0.0 < model.discount <= 1.0:
            raise SettingError(f"{model.name}: discount must lie in (0, 1], got {model.discount}")
        self._model = model
        self._kernels = model.kernels.with_policy(rollout=self._rollout, leaf_value=self._leaf_value)
        lo, hi = model.reward_range
        self.exploration = float(self.config.exploration if self.config.exploration is not None else hi - lo)
        self._log_gamma = math.log(model.discount)
        groups = model.action_groups
        self._groups = np.arange(model.n_actions, dtype=np.int64) if groups is None else np.asarray(groups, np.int64)
        self._n_groups = int(self._groups.max()) + 1 if len(self._groups) else 0
        self.reset()

    def reset(self) -> None:
        """Forget every kept statistic (a new episode starts)."""
        self._searched = None
        self._kept = None

    def advance(self, action: int, observation: int) -> bool:
        """Move the kept tree's root to the node after ``action`` and ``observation``.

        Returns True when that node existed (its statistics seed the next search); False when
        there is nothing to keep, and the next search starts afresh.
        """
        action = self.model.check_action(action)
        tree, self._searched, self._kept = self._searched, None, None
        if tree is None:
            return False
        child = tree.child(action, int(observation))
        if child < 0:
            return False
        self._kept = tree.subtree(child)
        return True

    def warm_up(self) -> float:
        """Compile or load every kernel now; return the seconds it took. The kept tree is dropped."""
        t0 = time.perf_counter()
        self._kernels.compile()
        rng = np.random.default_rng(0)
        belief = ParticleBelief.from_model(self.model, 4, rng)
        try:
            self.plan(belief, rng, simulations=2, time_limit_s=None)
            self.advance(0, 0)
        except NoDecisionError:
            pass
        self.reset()
        return time.perf_counter() - t0

    def plan(
        self,
        belief: ParticleBelief,
        rng: np.random.Generator,
        *,
        simulations: int | None | Literal["config"] = "config",
        time_limit_s: float | None | Literal["config"] = "config",
        cancel: threading.Event | None = None,
        min_simulations: int = 0,
        default_action: int | None = None,
        preference: np.ndarray | None = None,
        paired_returns: bool = False,
    ) -> tuple[int, SearchInfo]:
        """Search from ``belief`` and return the chosen action with the search figures.

        ``simulations`` and ``time_limit_s`` override the configured budget for this call.
        Setting ``cancel`` stops the search at the next batch boundary; the best action so
        far is returned if any simulation finished. The deadline and ``cancel`` take effect only
        once ``min_simulations`` have run (a floor, capped by ``simulations``).
        With a root sweep, ``default_action`` (a prior choice, such as a heuristic's) is kept
        unless the search finds a group better by ``default_z`` paired standard errors.
        ``preference`` (a score per action, higher preferred; a group's is its actions' highest)
        breaks the ties the search cannot resolve instead: of the groups within ``default_z``
        paired standard errors of the best mean return, the most preferred is chosen (see
        :func:`preferred_among_ties`), so two searches of one belief choose alike where the
        returns cannot tell the moves apart. Give at most one of the two; without a sweep both are
        ignored. With a root sweep, ``paired_returns`` keeps the sweep's returns particle by
        particle in :attr:`SearchInfo.paired_returns`.
        """
        sims, limit, floor, preference = self._budget(
            belief, simulations, time_limit_s, min_simulations, default_action, preference
        )
        start = time.perf_counter()
        deadline = None if limit is None else start + limit
        k = self._kernels
        n_actions = self.model.n_actions
        # Room for a moderate search up front; larger ones grow the arrays as they go.
        tree = self._kept if self._kept is not None else _Tree(n_actions, min(sims or 4096, 4096) + 1)
        self.reset()
        reused = int(tree.v_visits[0])
        stats = np.zeros(N_STATS, dtype=np.int64)
        sweep_state = np.array([0, self._n_groups, 0], dtype=np.int64)
        # Paired returns only for a default to test or when asked; a sweep row holds at least one simulation.
        paired = self.config.root_sweep and (default_action is not None or preference is not None or paired_returns)
        sweep_rows = min(sims or 4096, 4096) + 1 if paired else 0
        sweep_returns = np.full((sweep_rows, max(self._n_groups, 1)), np.nan)
        root_legal = np.zeros(n_actions, dtype=np.bool_)
        states = np.ascontiguousarray(belief.states, dtype=np.float64)
        cumulative = np.cumsum(belief.weights)
        per_sim_s = 0.0
        batch = 1  # the first batch times one simulation: a slow model cannot overrun a deadline
        reason: Literal["simulations", "deadline", "cancelled"] = "simulations"
        while True:
            done = int(stats[STAT_SIMS])
            if sims is not None and done >= sims:
                reason = "simulations"
                break
            now = time.perf_counter()
            if done >= floor:  # below the floor, neither the deadline nor cancel stops the search
                if cancel is not None and cancel.is_set():
                    reason = "cancelled"
                    break
                if deadline is not None and now >= deadline:
                    reason = "deadline"
                    break
            if deadline is not None and now < deadline and per_sim_s > 0:
                batch = min(batch, max(1, int((deadline - now) / per_sim_s)))
            if done < floor:  # the floor ends on a batch boundary: it is the same search as that budget
                batch = min(batch, floor - done)
            if sims is not None:
                batch = min(batch, sims - done)
            ran = search(
                k.gen, k.legal, k.rollout, k.leaf_value, k.exogenous, k.params, states, cumulative, n_actions,
                tree.v_visits, tree.v_first_q, tree.v_obs, tree.v_sibling,
                tree.q_visits, tree.q_value, tree.q_child, tree.sizes,
                batch, self.config.max_depth, self._log_gamma, self.exploration, self.config.backup == "max",
                rng, stats, root_legal, self._groups, self._n_groups, self.config.root_sweep, sweep_state,
                self.config.max_depth if self.config.tree_depth is None else self.config.tree_depth,
                sweep_returns,
            )  # fmt: skip
            full = ran < batch  # stopped early: the tree or the sweep rows could not hold another simulation
            if ran > 0:
                per_sim_s = (time.perf_counter() - now) / ran
                batch = max(1, int(self.config.batch_time_s / per_sim_s))
            if full and paired and sweep_state[2] >= sweep_returns.shape[0]:
                sweep_returns = np.concatenate([sweep_returns, np.full_like(sweep_returns, np.nan)])
            elif full:
                tree.grow()
        release_exogenous(k.exogenous, k.params, states[0], rng)
        elapsed = time.perf_counter() - start
        if self.config.reuse_tree:
            self._searched = tree
        swept = sweep_returns[: sweep_state[2]] if paired else None  # the sweep's rows in use
        return self._outcome(
            tree, stats, root_legal, reason, elapsed, reused, swept, default_action, preference, paired_returns
        )

    def _budget(
        self,
        belief: ParticleBelief,
        simulations: int | None | Literal["config"],
        time_limit_s: float | None | Literal["config"],
        min_simulations: int,
        default_action: int | None,
        preference: np.ndarray | None,
    ) -> tuple[int | None, float | None, int, np.ndarray | None]:
        """:meth:`plan`'s arguments checked: (simulations, time limit, floor of simulations, the
        preference as floats). :class:`SettingError` for a bad budget or choice rule,
        ``ValueError`` for a belief of the wrong width."""
        sims = self.config.simulations if simulations == "config" else simulations
        limit = self.config.time_limit_s if time_limit_s == "config" else time_limit_s
        if sims is None and limit is None:
            raise SettingError("planner: give a simulation budget, a time limit, or both")
        if sims is not None and sims < 1:
            raise SettingError(f"planner: simulations must be at least 1, got {sims}")
        if limit is not None and not limit > 0:
            raise SettingError(f"planner: time_limit_s must be positive, got {limit}")
        if min_simulations < 0:
            raise SettingError(f"planner: min_simulations must be non-negative, got {min_simulations}")
        if default_action is not None and preference is not None:
            raise SettingError("planner: give a default action or a preference, not both")
        if preference is not None:
            preference = np.asarray(preference, dtype=np.float64)
            if preference.shape != (self.model.n_actions,):
                raise SettingError(
                    f"planner: a preference is one score per action ({self.model.n_actions}),"
                    f" got shape {preference.shape}"
                )
            if not np.all(np.isfinite(preference)):
                raise SettingError("planner: a preference's scores must be finite (no NaN or infinity)")
        floor = int(min_simulations) if sims is None else min(int(min_simulations), sims)
        if belief.states.shape[1] != self.model.state_dim:
            raise ValueError(
                f"planner: belief states have {belief.states.shape[1]} columns; "
                f"the model expects {self.model.state_dim}"
            )
        return sims, limit, floor, preference

    def _outcome(
        self,
        tree: _Tree,
        stats: np.ndarray,
        root_legal: np.ndarray,
        reason: Literal["simulations", "deadline", "cancelled"],
        elapsed: float,
        reused: int,
        swept: np.ndarray | None,
        default_action: int | None,
        preference: np.ndarray | None,
        paired_returns: bool,
    ) -> tuple[int, SearchInfo]:
        """The action a finished search chooses, and its figures; raises when it can choose none.
        ``swept`` is the root sweep's paired returns, None when they were not kept."""
        visits, values = tree.root_statistics()
        # Statistics inherited through advance() may cover actions no current particle allows.
        visits[~root_legal] = 0
        values[~root_legal] = np.nan
        done = int(stats[STAT_SIMS])
        if done == 0 or not np.any(visits > 0):
            self._searched = None
            raise self._no_decision(reason, done)
        if not np.all(np.isfinite(values[visits > 0])):
            self._searched = None
            raise ValueError(
                f"{self.model.name}: the search produced non-finite action values (NaN or infinite rewards?)"
            )
        kept = None
        if swept is not None and default_action is not None:
            kept = self._default_group(int(default_action), swept, root_legal)
        elif swept is not None and preference is not None:
            kept = self._preferred_group(preference, swept, root_legal)
        action = self._choose(visits, values, kept)
        return action, SearchInfo(
            action=action,
            simulations=int(stats[STAT_SIMS]),
            model_steps=int(stats[STAT_STEPS]),
            elapsed_s=elapsed,
            tree_depth=int(stats[STAT_TREE_DEPTH]),
            max_depth=int(stats[STAT_DEPTH]),
            visits=visits,
            values=values,
            stop_reason=reason,
            reused_simulations=reused,
            tree_nodes=int(tree.sizes[0]),
            paired_returns=swept.copy() if swept is not None and paired_returns else None,
        )

    def _default_group(self, default_action: int, returns: np.ndarray, root_legal: np.ndarray) -> int | None:
        """The group to choose given a default action: the default's, unless the group of the best
        mean return beats it by more than ``default_z`` standard errors of the paired difference.
        None when the default was not legal or no particle tried it (the search alone decides)."""
        if not 0 <= default_action < len(root_legal) or not root_legal[default_action]:
            return None
        home = int(self._groups[default_action])
        if returns.shape[0] == 0 or not np.any(np.isfinite(returns[:, home])):
            return None
        best, best_mean = home, -np.inf
        for g in range(self._n_groups):
            gap = None if g == home else paired_difference(returns, g, home)
            if gap is not None and gap[0] > self.config.default_z * gap[1] and gap[0] > best_mean:
                best, best_mean = g, gap[0]
        return best

    def _preferred_group(self, preference: np.ndarray, returns: np.ndarray, root_legal: np.ndarray) -> int | None:
        """The most preferred group of those the paired returns cannot tell from the best (see
        :func:`preferred_among_ties`); a group's preference is its legal actions' highest. None
        when no group has two paired returns (the search alone decides)."""
        scores = np.full(returns.shape[1], -np.inf)
        for g in np.unique(self._groups[root_legal]):
            scores[g] = preference[(self._groups == g) & root_legal].max()
        return preferred_among_ties(returns, scores, self.config.default_z)

    def _choose(self, visits: np.ndarray, values: np.ndarray, group: int | None = None) -> int:
        """The root action: first the best group of actions (or ``group`` when given), then the
        best action in it.

        A group's value is the visit-weighted mean of its actions' values (UCB1 within a group
        visits its best action most), its visits their sum; without groups each action is one.
        """
        tried = np.flatnonzero(visits > 0)
        if group is not None and np.any(self._groups[tried] == group):
            tried = tried[self._groups[tried] == group]
        elif self._n_groups < len(visits):
            groups = self._groups[tried]
            group_visits = np.bincount(groups, weights=visits[tried], minlength=self._n_groups)
            group_sums = np.bincount(groups, weights=visits[tried] * values[tried], minlength=self._n_groups)
            seen = np.flatnonzero(group_visits > 0)
            score = (
                group_visits[seen]
                if self.config.action_selection == "visits"
                else (group_sums[seen] / group_visits[seen])
            )
            tried = tried[groups == seen[int(np.argmax(score))]]
        if self.config.action_selection == "visits":
            return int(tried[np.argmax(visits[tried])])
        return int(tried[np.argmax(values[tried])])

    def _no_decision(self, reason: str, sims: int) -> NoDecisionError:
        if sims > 0:
            return NoLegalActionError(
                f"{self.model.name}: no legal action in any of the {sims} root states sampled from the belief"
                " (is the episode over?)"
            )
        if reason == "cancelled":
            return SearchCancelledError(f"{self.model.name}: search cancelled before any simulation finished")
        return NoSimulationError(f"{self.model.name}: the budget ended before any simulation finished")
