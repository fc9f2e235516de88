"""Cross-check HARPS's POMCP against an independent implementation: pomdp-py's POMCP.

The script runs whole episodes of Tiger or RockSample(7,8) with ``pomdp_py.POMCP`` and its
particle belief update, and prints the mean discounted return, its standard error
(sample std / sqrt(E)), the number of episodes and the simulation throughput.

pomdp-py is *not* a dependency of HARPS; install it in a throw-away virtual environment::

    python3 -m venv /tmp/pomdppy-venv
    /tmp/pomdppy-venv/bin/pip install pomdp-py          # 1.3.5.1 ships compiled Cython wheels
    /tmp/pomdppy-venv/bin/python benchmarks/crosscheck_pomdp_py.py \\
        --problem tiger|rocksample --episodes E --sims N --seed S [--exploration C] [--json]

With ``--json`` the last stdout line is one JSON object with the keys ``return_mean``,
``return_sem``, ``episodes``, ``sims_per_s``, ``pomdp_py_version`` and ``settings`` (plus a few
diagnostic extras). Per-episode progress goes to stderr.

The problems are written here to HARPS's own definitions (core/pomdp/problems/tiger.py and
core/pomdp/problems/rocksample.py), not taken from pomdp-py's bundled examples, whose conventions
differ (e.g. their Tiger resets after a door opens, their RockSample treats legality and the
east exit differently).

Where pomdp-py's API forces a deviation:

* pomdp-py has no notion of a terminal state: every simulation and rollout runs to
  ``max_depth``. Episode ends (a door opens, the robot exits east) are therefore modelled as an
  absorbing zero-reward TERMINAL state with a single legal action and a fixed observation
  ("nothing" for Tiger, "none" for RockSample).
  Values are unchanged (every step after the end adds 0), but planning time is spent on the
  padding, so sims/s is lower than a terminal-aware planner would reach on the same models.
* The real episode still stops at the terminal transition; the planner is never asked to act
  in TERMINAL.
* If the real observation was never (or only once) simulated, ``POMCP.update`` raises "Particle
  deprivation"; we then fall back to pomdp-py's own ``update_particles_belief`` (rejection
  filtering of the previous particles) and rebuild the tree. Such events are counted
  (``particle_deprivations`` in the JSON summary).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import io
import json
import math
import random
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

try:
    import pomdp_py
except ImportError:  # pragma: no cover - only hit when run outside the cross-check venv
    sys.exit("pomdp-py is not installed: create a venv and `pip install pomdp-py` (see the docstring)")

DISCOUNT = 0.95
MAX_DEPTH = 90
MAX_DECISIONS = 100
NUM_PARTICLES = 1000
DEFAULT_EXPLORATION = {"tiger": 110.0, "rocksample": 20.0}


# --------------------------------------------------------------------------------------------
# Shared value types. pomdp-py keys its search tree on hash/eq of actions and observations, so
# each type is a small immutable value with a precomputed hash.
# --------------------------------------------------------------------------------------------


class _Indexed:
    """A value identified by an integer index (HARPS's numbering of actions or observations)."""

    def __init__(self, index: int, name: str) -> None:
        self.index = index
        self.name = name

    def __hash__(self) -> int:
        return self.index

    def __eq__(self, other: object) -> bool:
        return isinstance(other, type(self)) and other.index == self.index

    def __repr__(self) -> str:
        return self.name


class NamedAction(_Indexed, pomdp_py.Action):
    """An action of HARPS's numbering."""


class NamedObservation(_Indexed, pomdp_py.Observation):
    """An observation of HARPS's numbering."""


class LegalRandomRollout(pomdp_py.RandomRollout):
    """Policy model whose legal actions depend on the state.

    pomdp-py uses ``get_all_actions(state=...)`` both to expand tree nodes and, through
    ``RandomRollout.rollout``, to draw rollout actions, so one function gives us both
    "expand legal actions only" and "uniform random over legal actions".
    """

    def __init__(self, legal: Callable[[pomdp_py.State | None], list[NamedAction]]) -> None:
        self._legal = legal

    def get_all_actions(
        self, state: pomdp_py.State | None = None, history: tuple[Any, ...] | None = None
    ) -> list[NamedAction]:
        return self._legal(state)

    def sample(self, state: pomdp_py.State, **kwargs: object) -> NamedAction:
        return random.choice(self._legal(state))


# --------------------------------------------------------------------------------------------
# Tiger (episodic: the episode ends when a door opens).
# --------------------------------------------------------------------------------------------

TIGER_LISTEN_ACCURACY = 0.85


class TigerState(pomdp_py.State):
    """0 = tiger-left, 1 = tiger-right, 2 = TERMINAL (a door has been opened)."""

    def __init__(self, index: int, name: str) -> None:
        self.index = index
        self.name = name
        self.terminal = index == 2

    def __hash__(self) -> int:
        return self.index

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TigerState) and other.index == self.index

    def __repr__(self) -> str:
        return self.name


TIGER_LEFT, TIGER_RIGHT, TIGER_DONE = (
    TigerState(i, n) for i, n in enumerate(("tiger-left", "tiger-right", "terminal"))
)
LISTEN, OPEN_LEFT, OPEN_RIGHT = (NamedAction(i, n) for i, n in enumerate(("listen", "open-left", "open-right")))
HEAR_LEFT, HEAR_RIGHT, NOTHING = (NamedObservation(i, n) for i, n in enumerate(("hear-left", "hear-right", "nothing")))
TIGER_ACTIONS = [LISTEN, OPEN_LEFT, OPEN_RIGHT]


class TigerTransition(pomdp_py.TransitionModel):
    def sample(self, state: TigerState, action: NamedAction) -> TigerState:
        if state.terminal or action.index != LISTEN.index:
            return TIGER_DONE
        return state


class TigerObservation(pomdp_py.ObservationModel):
    def sample(self, next_state: TigerState, action: NamedAction) -> NamedObservation:
        if next_state.terminal or action.index != LISTEN.index:
            return NOTHING
        correct = random.random() < TIGER_LISTEN_ACCURACY
        return HEAR_LEFT if (next_state.index == TIGER_LEFT.index) == correct else HEAR_RIGHT


class TigerReward(pomdp_py.RewardModel):
    def sample(self, state: TigerState, action: NamedAction, next_state: TigerState) -> float:
        if state.terminal:
            return 0.0
        if action.index == LISTEN.index:
            return -1.0
        opened_tiger = (action.index == OPEN_LEFT.index) == (state.index == TIGER_LEFT.index)
        return -100.0 if opened_tiger else 10.0


def tiger_legal(state: pomdp_py.State | None) -> list[NamedAction]:
    # One action in TERMINAL keeps pomdp-py's unavoidable post-terminal padding cheap.
    if state is not None and state.terminal:
        return [LISTEN]
    return TIGER_ACTIONS


def tiger_initial_belief() -> pomdp_py.Particles:
    histogram = pomdp_py.Histogram({TIGER_LEFT: 0.5, TIGER_RIGHT: 0.5})
    return pomdp_py.Particles.from_histogram(histogram, num_particles=NUM_PARTICLES)


def tiger_initial_state() -> TigerState:
    return TIGER_LEFT if random.random() < 0.5 else TIGER_RIGHT


# --------------------------------------------------------------------------------------------
# RockSample(7,8), Silver & Veness (2010) instance and legal-action conventions.
# --------------------------------------------------------------------------------------------

RS_SIZE = 7
RS_ROCKS: tuple[tuple[int, int], ...] = ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6))
RS_START = (0, 3)
RS_HALF_EFFICIENCY_DISTANCE = 20.0
RS_ROCK_AT = {cell: i for i, cell in enumerate(RS_ROCKS)}
NORTH, EAST, SOUTH, WEST, SAMPLE = range(5)
FIRST_CHECK = 5
RS_ACTIONS = [NamedAction(i, n) for i, n in enumerate(("north", "east", "south", "west", "sample"))] + [
    NamedAction(FIRST_CHECK + i, f"check-{i}") for i in range(len(RS_ROCKS))
]
OBS_NONE, OBS_GOOD, OBS_BAD = (NamedObservation(i, n) for i, n in enumerate(("none", "good", "bad")))


class RockState(pomdp_py.State):
    """Robot cell plus bit masks over the rocks (good / already collected), or TERMINAL."""

    def __init__(self, x: int, y: int, good: int, collected: int, terminal: bool = False) -> None:
        self.x, self.y, self.good, self.collected, self.terminal = x, y, good, collected, terminal
        self._key = (x, y, good, collected, terminal)
        self._hash = hash(self._key)

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RockState) and other._key == self._key

    def __repr__(self) -> str:
        return "RockState(terminal)" if self.terminal else f"RockState{self._key[:4]}"


RS_DONE = RockState(-1, -1, 0, 0, terminal=True)
_ROCK_STATES: dict[tuple[int, int, int, int], RockState] = {}


def rock_state(x: int, y: int, good: int, collected: int) -> RockState:
    # Interning avoids re-allocating the same few thousand states millions of times.
    key = (x, y, good, collected)
    state = _ROCK_STATES.get(key)
    if state is None:
        state = _ROCK_STATES[key] = RockState(x, y, good, collected)
    return state


def check_efficiency(x: int, y: int, rock: int) -> float:
    rx, ry = RS_ROCKS[rock]
    efficiency: float = 0.5 * (1.0 + 2.0 ** (-math.hypot(rx - x, ry - y) / RS_HALF_EFFICIENCY_DISTANCE))
    return efficiency


def uncollected_rock_here(state: RockState) -> int:
    """Index of an uncollected rock under the robot, or -1."""
    rock = RS_ROCK_AT.get((state.x, state.y), -1)
    if rock >= 0 and (state.collected >> rock) & 1:
        return -1
    return rock


class RockTransition(pomdp_py.TransitionModel):
    def sample(self, state: RockState, action: NamedAction) -> RockState:
        if state.terminal:
            return state
        a, x, y = action.index, state.x, state.y
        if a == EAST and x + 1 >= RS_SIZE:
            return RS_DONE
        # Illegal moves are never chosen (legality filters them); clamping just keeps them safe.
        if a == NORTH:
            return rock_state(x, min(y + 1, RS_SIZE - 1), state.good, state.collected)
        if a == EAST:
            return rock_state(x + 1, y, state.good, state.collected)
        if a == SOUTH:
            return rock_state(x, max(y - 1, 0), state.good, state.collected)
        if a == WEST:
            return rock_state(max(x - 1, 0), y, state.good, state.collected)
        if a == SAMPLE:
            rock = uncollected_rock_here(state)
            if rock >= 0:
                bit = 1 << rock
                return rock_state(x, y, state.good & ~bit, state.collected | bit)
        return state


class RockObservation(pomdp_py.ObservationModel):
    def sample(self, next_state: RockState, action: NamedAction) -> NamedObservation:
        # Checks do not move the robot, so the next state's cell is the cell checked from.
        if next_state.terminal or action.index < FIRST_CHECK:
            return OBS_NONE
        rock = action.index - FIRST_CHECK
        is_good = bool((next_state.good >> rock) & 1)
        correct = random.random() < check_efficiency(next_state.x, next_state.y, rock)
        return OBS_GOOD if is_good == correct else OBS_BAD


class RockReward(pomdp_py.RewardModel):
    def sample(self, state: RockState, action: NamedAction, next_state: RockState) -> float:
        if state.terminal:
            return 0.0
        if action.index == EAST and state.x + 1 >= RS_SIZE:
            return 10.0
        if action.index == SAMPLE:
            rock = uncollected_rock_here(state)
            if rock < 0:
                return -10.0  # illegal, never chosen; same value HARPS uses
            return 10.0 if (state.good >> rock) & 1 else -10.0
        return 0.0


_RS_LEGAL: dict[tuple[int, int, int], list[NamedAction]] = {}


def rocksample_legal(state: pomdp_py.State | None) -> list[NamedAction]:
    if state is None:
        return RS_ACTIONS
    if state.terminal:
        return [RS_ACTIONS[EAST]]  # see tiger_legal: cheap post-terminal padding
    key = (state.x, state.y, state.collected)
    legal = _RS_LEGAL.get(key)
    if legal is None:
        legal = [RS_ACTIONS[EAST]]
        if state.y + 1 < RS_SIZE:
            legal.insert(0, RS_ACTIONS[NORTH])
        if state.y - 1 >= 0:
            legal.append(RS_ACTIONS[SOUTH])
        if state.x - 1 >= 0:
            legal.append(RS_ACTIONS[WEST])
        if uncollected_rock_here(state) >= 0:
            legal.append(RS_ACTIONS[SAMPLE])
        legal += [RS_ACTIONS[FIRST_CHECK + i] for i in range(len(RS_ROCKS)) if not (state.collected >> i) & 1]
        _RS_LEGAL[key] = legal
    return legal


def rocksample_initial_state() -> RockState:
    good = sum(1 << i for i in range(len(RS_ROCKS)) if random.random() < 0.5)
    return rock_state(RS_START[0], RS_START[1], good, 0)


def rocksample_initial_belief() -> pomdp_py.Particles:
    return pomdp_py.Particles([rocksample_initial_state() for _ in range(NUM_PARTICLES)])


# --------------------------------------------------------------------------------------------
# Running episodes.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    name: str
    transition: pomdp_py.TransitionModel
    observation: pomdp_py.ObservationModel
    reward: pomdp_py.RewardModel
    legal: Callable[[pomdp_py.State | None], list[NamedAction]]
    initial_belief: Callable[[], pomdp_py.Particles]
    initial_state: Callable[[], pomdp_py.State]


PROBLEMS: dict[str, Problem] = {
    "tiger": Problem(
        "tiger",
        TigerTransition(),
        TigerObservation(),
        TigerReward(),
        tiger_legal,
        tiger_initial_belief,
        tiger_initial_state,
    ),
    "rocksample": Problem(
        "rocksample",
        RockTransition(),
        RockObservation(),
        RockReward(),
        rocksample_legal,
        rocksample_initial_belief,
        rocksample_initial_state,
    ),
}


@dataclass(frozen=True)
class Settings:
    problem: str
    episodes: int
    sims: int
    seed: int
    exploration: float
    max_depth: int = MAX_DEPTH
    discount: float = DISCOUNT
    max_decisions: int = MAX_DECISIONS
    particles: int = NUM_PARTICLES


@dataclass
class EpisodeResult:
    discounted_return: float
    decisions: int
    sims: int
    planning_s: float
    reinvigorations: int = 0
    deprivations: int = 0
    actions: list[str] = field(default_factory=list)


def update_belief(
    planner: pomdp_py.POMCP, agent: pomdp_py.Agent, problem: Problem, action: NamedAction, observation: NamedObservation
) -> tuple[bool, bool]:
    """pomdp-py's POMCP belief update; returns (reinvigorated, deprived).

    ``particle_reinvigoration`` prints a line whenever it tops the node's particles up, which
    would clutter stdout (and the --json contract), so we capture it and count it instead.
    """
    prior = agent.belief
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            planner.update(agent, action, observation)
        return "reinvigoration" in captured.getvalue(), False
    except ValueError:  # "Particle deprivation": the real (a, o) node holds no particles
        agent.set_belief(filter_particles(prior, action, observation, problem))
        agent.tree = None  # next plan() builds a fresh root from the filtered belief
        return True, True


def filter_particles(
    prior: pomdp_py.Particles, action: NamedAction, observation: NamedObservation, problem: Problem
) -> pomdp_py.Particles:
    """Fallback belief update for particle deprivation.

    First pomdp-py's own ``update_particles_belief`` (one pass of rejection filtering over the
    prior particles); if no particle survives even that, keep drawing from the prior until
    enough do, since an empty belief would end the run.
    """
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            return pomdp_py.update_particles_belief(prior, action, observation, problem.observation, problem.transition)
        except ValueError:
            pass
    accepted: list[pomdp_py.State] = []
    for _ in range(1000 * NUM_PARTICLES):
        next_state = problem.transition.sample(prior.random(), action)
        if problem.observation.sample(next_state, action) == observation:
            accepted.append(next_state)
            if len(accepted) == NUM_PARTICLES:
                return pomdp_py.Particles(accepted)
    raise RuntimeError(f"belief update failed: observation {observation} after {action} looks impossible")


def run_episode(problem: Problem, settings: Settings) -> EpisodeResult:
    agent = pomdp_py.Agent(
        problem.initial_belief(),
        LegalRandomRollout(problem.legal),
        problem.transition,
        problem.observation,
        problem.reward,
    )
    env = pomdp_py.Environment(problem.initial_state(), problem.transition, problem.reward)
    planner = pomdp_py.POMCP(
        max_depth=settings.max_depth,
        num_sims=settings.sims,
        discount_factor=settings.discount,
        exploration_const=settings.exploration,
        rollout_policy=agent.policy_model,
    )
    result = EpisodeResult(0.0, 0, 0, 0.0)
    for t in range(settings.max_decisions):
        start = time.perf_counter()
        action = planner.plan(agent)
        result.planning_s += time.perf_counter() - start
        result.sims += planner.last_num_sims
        result.decisions += 1
        result.actions.append(action.name)

        reward = env.state_transition(action, execute=True)
        observation = env.provide_observation(problem.observation, action)
        result.discounted_return += settings.discount**t * reward
        if env.state.terminal:
            break
        # POMCP.update re-roots the tree at the agent's history, so the history must come first.
        agent.update_history(action, observation)
        reinvigorated, deprived = update_belief(planner, agent, problem, action, observation)
        result.reinvigorations += reinvigorated
        result.deprivations += deprived
    return result


def seed_everything(seed: int) -> None:
    # pomdp-py draws all of its randomness from Python's `random`; numpy is seeded in case a
    # future pomdp-py version or helper uses its global generator.
    random.seed(seed)
    np.random.seed(seed)


def cython_in_use() -> bool:
    import pomdp_py.algorithms.pomcp as pomcp_module

    return not pomcp_module.__file__.endswith(".py")


def summarize(settings: Settings, results: Sequence[EpisodeResult]) -> dict[str, Any]:
    returns = [r.discounted_return for r in results]
    sem = statistics.stdev(returns) / math.sqrt(len(returns)) if len(returns) > 1 else float("nan")
    planning_s = sum(r.planning_s for r in results)
    return {
        "return_mean": statistics.fmean(returns),
        "return_sem": sem,
        "episodes": len(results),
        "sims_per_s": sum(r.sims for r in results) / planning_s if planning_s > 0 else float("nan"),
        "pomdp_py_version": importlib.metadata.version("pomdp-py"),
        "settings": asdict(settings),
        "decisions_mean": statistics.fmean(r.decisions for r in results),
        "cython": cython_in_use(),
        "reinvigorations": sum(r.reinvigorations for r in results),
        "particle_deprivations": sum(r.deprivations for r in results),
        "planning_s_total": planning_s,
    }


def parse_args(argv: Sequence[str] | None = None) -> tuple[Settings, bool]:
    """Returns the run's settings and whether to end stdout with a JSON summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problem", choices=sorted(PROBLEMS), required=True)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--sims", type=int, default=1000, help="POMCP simulations per decision")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--exploration", type=float, default=None, help="UCB constant (tiger 110, rocksample 20)")
    parser.add_argument("--json", action="store_true", help="end stdout with one JSON summary line")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.sims < 1:
        parser.error("--episodes and --sims must be positive")
    exploration = DEFAULT_EXPLORATION[args.problem] if args.exploration is None else args.exploration
    return Settings(args.problem, args.episodes, args.sims, args.seed, exploration), args.json


def main(argv: Sequence[str] | None = None) -> None:
    settings, as_json = parse_args(argv)
    problem = PROBLEMS[settings.problem]
    seed_everything(settings.seed)

    results: list[EpisodeResult] = []
    for episode in range(settings.episodes):
        result = run_episode(problem, settings)
        results.append(result)
        print(
            f"episode {episode + 1}/{settings.episodes}: return {result.discounted_return:.3f}, "
            f"{result.decisions} decisions, {result.sims / result.planning_s:.0f} sims/s, "
            f"{result.reinvigorations} reinvigorations, {result.deprivations} deprivations, "
            f"actions {' '.join(result.actions)}",
            file=sys.stderr,
            flush=True,
        )

    summary = summarize(settings, results)
    print(f"pomdp-py {summary['pomdp_py_version']} (cython: {summary['cython']}), {settings}")
    print(
        f"{settings.problem}: {summary['episodes']} episodes, discounted return "
        f"{summary['return_mean']:.3f} +- {summary['return_sem']:.3f} (sem), "
        f"{summary['decisions_mean']:.2f} decisions/episode, {summary['sims_per_s']:.0f} sims/s, "
        f"{summary['particle_deprivations']} particle deprivations"
    )
    if as_json:
        print(json.dumps(summary))


if __name__ == "__main__":
    main()
