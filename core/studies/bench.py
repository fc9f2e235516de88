"""Benchmarks of the planner and filter on whole episodes (``harps bench``).

Speed is measured only here and in ``benchmarks/`` scripts, never in unit tests. The figures:
simulations and model steps per second of planning time, the median time of a planning step,
the mean belief-update time, and the mean discounted return with its standard error.

Tiger and RockSample play :func:`~harps.core.pomdp.episode.run_episode`. HARPS plays whole
missions through :class:`~harps.core.mission.session.Session`, the code every trial runs: the
default scenario with three sketches made before the start, a simulated operator who answers
the robot's questions (and volunteers nothing), predictive planning. A planning step there is a
plan made at a decision or the forecast made during an action (all its branches together).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from harps.core.domain.codebook import Codebook, Sketch, make_sketch, parse_speed
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import Scenario, load_scenario
from harps.core.errors import SettingError
from harps.core.mission.events import Decision, Event, TrialEnded
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import PlannerKind, harps_search
from harps.core.pomdp.belief import BootstrapFilter, ParticleBelief, systematic_resample
from harps.core.pomdp.episode import run_episode
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.pomcp import POMCP, PlannerConfig
from harps.core.pomdp.problems.rocksample import RockSample
from harps.core.pomdp.problems.tiger import Tiger
from harps.core.sim.human import SimulatedHumanConfig


@dataclass(frozen=True)
class BenchSettings:
    """What one benchmark run does."""

    problem: str = "rocksample"
    """Which problem: harps, tiger or rocksample."""
    simulations: int = 1000
    """Simulations per decision."""
    episodes: int = 10
    """Episodes to play."""
    particles: int = 10_000
    """Particles in the belief."""
    max_steps: int = 100
    """Decisions per episode at most (Tiger and RockSample; a HARPS mission ends by capture or its flight time)."""
    seed: int = 0
    """Episode e uses seed + e."""
    exploration: float | None = None
    """UCB1 exploration constant; None for the problem's default."""
    backup: Literal["mean", "max"] | None = None
    """Value backup, "mean" or "max"; None for the problem's default."""
    max_depth: int | None = None
    """Maximum simulation depth in actions; None for the problem's default."""
    planner: PlannerKind = "predictive"
    """HARPS: plan during each action per likely observation (the paper's, and the figure kept
    comparable across versions), once on the dynamics alone, or when each action ends (as trials
    do; both one search per decision, as Tiger and RockSample)."""


@dataclass(frozen=True)
class BenchResult:
    """The figures of a benchmark run (the keys of ``harps bench --json``)."""

    problem: str
    """The problem benchmarked."""
    sims_per_s: float
    """Simulations per second of planning time."""
    steps_per_s: float
    """Generative model steps (tree and rollouts) per second of planning time."""
    decision_ms_median: float
    """Median wall-clock time of one planning step (a decision; for HARPS also a whole forecast)."""
    update_ms_mean: float
    """Mean wall-clock time of one belief update (HARPS: one simulated second of 10k particles)."""
    return_mean: float
    """Mean discounted return over the episodes."""
    return_sem: float | None
    """Standard error of the mean return; None with a single episode."""
    episodes: int
    """Episodes played."""
    decisions: int
    """Decisions taken over all episodes."""
    simulations: int
    """Simulations run over all planning steps."""
    warmup_s: float
    """Seconds spent compiling or loading the compiled kernels before any timing."""
    settings: dict[str, Any]
    """The settings of the run, with the planner defaults filled in."""

    def to_json(self) -> dict[str, Any]:
        """The JSON object printed by ``harps bench --json``."""
        return asdict(self)


HARPS_MISSION = SessionConfig(
    mode="active",
    rollout="random",
    human_model=SimulatedHumanConfig(sketch_interval_s=None, statement_interval_s=None),
    close_search=None,
    tie_break="none",
)
"""The HARPS bench's mission: the operator answers (true accuracy and availability 0.9) and does
nothing else; the three sketches of :data:`BENCH_SKETCHES` are made before the start. Random
rollouts, no close search and no tie-break, so every decision is one search of the budget and the
speed figures stay comparable with the generic problems' and with earlier versions."""

DEFAULT_PLANNERS: dict[str, dict[str, Any]] = {
    "tiger": {"exploration": 110.0, "backup": "max", "max_depth": 90},
    "rocksample": {"exploration": 20.0, "backup": "mean", "max_depth": 90},
    "harps": {
        "exploration": HARPS_MISSION.search.exploration,
        "backup": HARPS_MISSION.search.backup,
        "max_depth": HARPS_MISSION.search.max_depth,
    },
}
"""Planner settings per problem when none are given. The Tiger constant is its reward span;
RockSample's is the span of a sample's reward. Tiger uses max backups, because mean backups at the
bench's budget do not see that listening pays (decision record 009). HARPS uses the mission's own
settings (:data:`~harps.core.planning.decision_maker.HARPS_SEARCH`)."""

BENCH_SKETCHES: tuple[tuple[str, str | None], ...] = (("Pond", "impassable"), ("Town", None), ("Woods", "slow"))
"""The sketches of ``harps bench``: true landmarks of the default scenario, drawn as their outlines."""

PROBLEMS = ("harps", "tiger", "rocksample")
"""What ``harps bench --problem`` takes."""


def bench_sketches(scenario: Scenario) -> list[Sketch]:
    """The sketches of :data:`BENCH_SKETCHES`, made from the true outlines of ``scenario``'s landmarks."""
    return [
        make_sketch(
            label,
            np.asarray(scenario.region(label).polygon, dtype=np.float64),
            scenario.sketch,
            scenario.area,
            None if meta is None else parse_speed(meta),
        )
        for label, meta in BENCH_SKETCHES
    ]


def bench_model(scenario: Scenario | None = None) -> HarpsModel:
    """The robot's model with the bench's three sketches (``benchmarks/filter_step.py`` times its filter)."""
    scenario = scenario or load_scenario("default")
    codebook = Codebook()
    for sketch in bench_sketches(scenario):
        codebook = codebook.add(sketch)
    return HarpsModel(scenario, codebook)


@dataclass(frozen=True)
class EpisodeFigures:
    """What one benchmark episode measured."""

    discounted_return: float
    """The episode's discounted return."""
    searches: Sequence[tuple[int, int, float]]
    """(simulations, model steps, wall seconds) of every planning step."""
    update_s: list[float]
    """Wall-clock seconds of every belief update (HARPS: of every simulated second)."""
    decisions: int
    """Decisions taken."""


def _planner_config(settings: BenchSettings) -> PlannerConfig:
    defaults = DEFAULT_PLANNERS[settings.problem]
    backup: Literal["mean", "max"] = defaults["backup"] if settings.backup is None else settings.backup
    return PlannerConfig(
        simulations=settings.simulations,
        exploration=defaults["exploration"] if settings.exploration is None else settings.exploration,
        backup=backup,
        max_depth=defaults["max_depth"] if settings.max_depth is None else settings.max_depth,
    )


def harps_bench_session(settings: BenchSettings, seed: int, scenario: Scenario | None = None) -> Session:
    """The mission one HARPS benchmark episode plays (see :data:`HARPS_MISSION`), sketches made."""
    scenario = scenario or load_scenario("default")
    search = _planner_config(settings)
    config = dataclasses.replace(
        HARPS_MISSION,
        planner=settings.planner,
        particles=settings.particles,
        search=harps_search(
            simulations=search.simulations,
            exploration=search.exploration,
            backup=search.backup,
            max_depth=search.max_depth,
        ),
    )
    session = Session(scenario, config, seed=seed)
    for sketch in bench_sketches(scenario):
        session.submit_sketch(sketch, source="bench")
    return session


def mission_return(events: list[Event], scenario: Scenario) -> float:
    """The discounted return of a mission from its events: -1 per question at its decision's time,
    the capture reward at the capture's (discount per simulated second)."""
    r = scenario.reward
    total = 0.0
    for e in events:
        if isinstance(e, Decision):
            total += r.discount_per_s**e.t * (r.question if e.question_id >= 0 else r.no_question)
        elif isinstance(e, TrialEnded) and e.captured:
            total += r.discount_per_s**e.t * r.capture
    return total


def _play_harps(settings: BenchSettings, seed: int, scenario: Scenario) -> EpisodeFigures:
    session = harps_bench_session(settings, seed, scenario)
    events: list[Event] = []
    session.run(events.append)
    return EpisodeFigures(
        mission_return(events, scenario),
        list(session.planning.searches),
        list(session.tracker.second_s),
        session.tally.decisions,
    )


def _play_generic(model: GenerativeModel, planner: POMCP, settings: BenchSettings, seed: int) -> EpisodeFigures:
    result = run_episode(model, planner, seed=seed, particles=settings.particles, max_steps=settings.max_steps)
    searches = [(d.info.simulations, d.info.model_steps, d.info.elapsed_s) for d in result.decisions]
    return EpisodeFigures(result.discounted_return, searches, result.update_s, len(result.decisions))


def warm_up(settings: BenchSettings) -> float:
    """Compile (or load from numba's cache) every kernel the episodes use; return the seconds taken."""
    t0 = time.perf_counter()
    if settings.problem == "harps":
        tiny = dataclasses.replace(settings, simulations=8, particles=64)
        session = harps_bench_session(tiny, seed=0)
        while not session.finished and session.time < 60.0:
            session.step()
    else:
        model = make_problem(settings.problem)
        POMCP(model, _planner_config(settings)).warm_up()
        rng = np.random.default_rng(0)
        belief = ParticleBelief.from_model(model, 8, rng)
        BootstrapFilter(model).update(belief, 0, 0, rng)
        systematic_resample(belief, rng)
    return time.perf_counter() - t0


def make_problem(name: str) -> GenerativeModel:
    """The model of a generic benchmark problem by name."""
    if name == "tiger":
        return Tiger()
    if name == "rocksample":
        return RockSample()
    raise SettingError(f"unknown problem {name!r}; choose one of: {', '.join(PROBLEMS)}")


def run_bench(settings: BenchSettings, progress: Callable[[int, int], None] | None = None) -> BenchResult:
    """Play ``settings.episodes`` episodes and measure; ``progress(done, total)`` after each episode."""
    if settings.problem not in PROBLEMS:
        raise SettingError(f"unknown problem {settings.problem!r}; choose one of: {', '.join(PROBLEMS)}")
    config = _planner_config(settings)
    warmup = warm_up(settings)
    if settings.problem == "harps":
        scenario = load_scenario("default")

        def play(seed: int) -> EpisodeFigures:
            return _play_harps(settings, seed, scenario)
    else:
        model = make_problem(settings.problem)
        planner = POMCP(model, config)

        def play(seed: int) -> EpisodeFigures:
            return _play_generic(model, planner, settings, seed)

    returns: list[float] = []
    search_s: list[float] = []
    update_s: list[float] = []
    sims = steps = decisions = 0
    for e in range(settings.episodes):
        figures = play(settings.seed + e)
        returns.append(figures.discounted_return)
        update_s.extend(figures.update_s)
        decisions += figures.decisions
        for n_sims, n_steps, seconds in figures.searches:
            search_s.append(seconds)
            sims += n_sims
            steps += n_steps
        if progress is not None:
            progress(e + 1, settings.episodes)
    planning = float(np.sum(search_s))
    n = len(returns)
    return BenchResult(
        problem=settings.problem,
        sims_per_s=sims / planning if planning > 0 else 0.0,
        steps_per_s=steps / planning if planning > 0 else 0.0,
        decision_ms_median=1e3 * float(np.median(search_s)),
        update_ms_mean=1e3 * float(np.mean(update_s)) if update_s else 0.0,
        return_mean=float(np.mean(returns)),
        return_sem=float(np.std(returns, ddof=1) / math.sqrt(n)) if n > 1 else None,
        episodes=n,
        decisions=decisions,
        simulations=sims,
        warmup_s=warmup,
        settings={
            **asdict(settings),
            "exploration": config.exploration,
            "backup": config.backup,
            "max_depth": config.max_depth,
        },
    )
