"""Benchmarks of the planner and filter on whole episodes (``harps bench``).

Speed is measured only here and in ``benchmarks/`` scripts, never in unit tests. The figures:
simulations and model steps per second of planning time, the median decision time, the mean
belief-update time, and the mean discounted return with its standard error.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from harps.core.domain.codebook import Codebook, make_sketch, parse_speed
from harps.core.domain.model import HarpsModel, observation
from harps.core.domain.questions import select_questions
from harps.core.domain.scenario import load_scenario
from harps.core.domain.sensors import NULL
from harps.core.domain.target_filter import TargetFilter
from harps.core.errors import SettingError
from harps.core.pomdp.belief import BootstrapFilter, ParticleBelief, systematic_resample
from harps.core.pomdp.episode import DecisionRecord, EpisodeResult, run_episode
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.pomcp import POMCP, PlannerConfig
from harps.core.pomdp.problems.rocksample import RockSample
from harps.core.pomdp.problems.tiger import Tiger
from harps.core.pomdp.seeding import spawn_streams
from harps.core.sim.world import World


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
    """Decisions per episode at most."""
    seed: int = 0
    """Episode e uses seed + e."""
    exploration: float | None = None
    """UCB1 exploration constant; None for the problem's default."""
    backup: str | None = None
    """Value backup, "mean" or "max"; None for the problem's default."""
    max_depth: int | None = None
    """Maximum simulation depth in actions; None for the problem's default."""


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
    """Median wall-clock time of one decision."""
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
    """Simulations run over all decisions."""
    warmup_s: float
    """Seconds spent compiling or loading the compiled kernels before any timing."""
    settings: dict
    """The settings of the run, with the planner defaults filled in."""

    def to_json(self) -> dict:
        """The JSON object printed by ``harps bench --json``."""
        return asdict(self)


DEFAULT_PLANNERS: dict[str, dict] = {
    "tiger": {"exploration": 110.0, "backup": "max", "max_depth": 90},
    "rocksample": {"exploration": 20.0, "backup": "mean", "max_depth": 90},
    "harps": {"exploration": 100.0, "backup": "mean", "max_depth": 20},
}
"""Planner settings per problem when none are given (why: README, Benchmarks). The Tiger
constant is its reward span; RockSample's is the span of a sample's reward. Tiger uses max
backups: with mean backups 1000 simulations are too few to see that listening pays. HARPS
looks 20 actions ahead (about 200 simulated seconds, where the per-second discount 0.99 has
fallen to 0.13); its constant is the capture reward."""

BENCH_SKETCHES: tuple[tuple[str, str | None], ...] = (("Pond", "impassable"), ("Town", None), ("Woods", "slow"))
"""The sketches of ``harps bench``: true landmarks of the default scenario, drawn as their outlines."""


def make_problem(name: str) -> GenerativeModel:
    """The model of a benchmark problem by name (HARPS: the default scenario with three sketches)."""
    if name == "tiger":
        return Tiger()
    if name == "rocksample":
        return RockSample()
    if name == "harps":
        return bench_harps_model()
    raise SettingError(f"unknown problem {name!r}; choose one of: harps, tiger, rocksample")


def bench_harps_model() -> HarpsModel:
    """The default scenario with the three sketches of :data:`BENCH_SKETCHES`."""
    scenario = load_scenario("default")
    codebook = Codebook()
    for label, meta in BENCH_SKETCHES:
        outline = np.asarray(scenario.region(label).polygon, dtype=np.float64)
        codebook = codebook.add(make_sketch(label, outline, scenario.sketch, scenario.area,
                                            None if meta is None else parse_speed(meta)))
    return HarpsModel(scenario, codebook)


def warm_up(model: GenerativeModel, planner: POMCP) -> float:
    """Compile (or load from numba's cache) every kernel the episodes use; return the seconds taken."""
    t0 = time.perf_counter()
    planner.warm_up()
    rng = np.random.default_rng(0)
    belief = ParticleBelief.from_model(model, 8, rng)
    BootstrapFilter(model).update(belief, 0, 0, rng)
    systematic_resample(belief, rng)
    if isinstance(model, HarpsModel):
        world = World(model.scenario, rng)
        tracker = TargetFilter(model)
        belief, _ = tracker.observe_flight(belief, world.fly_to(int(world.moves()[0])), rng)
        tracker.fuse_answer(belief, 0, NULL, rng)
        select_questions(model, belief)
    return time.perf_counter() - t0


def run_bench(settings: BenchSettings, progress: Callable[[int, int], None] | None = None) -> BenchResult:
    """Play ``settings.episodes`` episodes and measure; ``progress(done, total)`` after each episode."""
    model = make_problem(settings.problem)
    defaults = DEFAULT_PLANNERS[settings.problem]
    exploration = defaults["exploration"] if settings.exploration is None else settings.exploration
    backup = defaults["backup"] if settings.backup is None else settings.backup
    max_depth = defaults["max_depth"] if settings.max_depth is None else settings.max_depth
    planner = POMCP(
        model,
        PlannerConfig(simulations=settings.simulations, exploration=exploration, backup=backup, max_depth=max_depth),
    )
    warmup = warm_up(model, planner)
    play = _play_harps if isinstance(model, HarpsModel) else _play_generic
    returns: list[float] = []
    decision_s: list[float] = []
    update_s: list[float] = []
    sims = 0
    steps = 0
    for e in range(settings.episodes):
        result = play(model, planner, settings, settings.seed + e)
        returns.append(result.discounted_return)
        update_s.extend(result.update_s)
        for d in result.decisions:
            decision_s.append(d.info.elapsed_s)
            sims += d.info.simulations
            steps += d.info.model_steps
        if progress is not None:
            progress(e + 1, settings.episodes)
    planning = float(np.sum(decision_s))
    n = len(returns)
    return BenchResult(
        problem=settings.problem,
        sims_per_s=sims / planning if planning > 0 else 0.0,
        steps_per_s=steps / planning if planning > 0 else 0.0,
        decision_ms_median=1e3 * float(np.median(decision_s)),
        update_ms_mean=1e3 * float(np.mean(update_s)) if update_s else 0.0,
        return_mean=float(np.mean(returns)),
        return_sem=float(np.std(returns, ddof=1) / math.sqrt(n)) if n > 1 else None,
        episodes=n,
        decisions=len(decision_s),
        simulations=sims,
        warmup_s=warmup,
        settings={**asdict(settings), "exploration": exploration, "backup": backup, "max_depth": max_depth},
    )


def _play_generic(model: GenerativeModel, planner: POMCP, settings: BenchSettings, seed: int) -> EpisodeResult:
    return run_episode(model, planner, seed=seed, particles=settings.particles, max_steps=settings.max_steps)


def _play_harps(model: HarpsModel, planner: POMCP, settings: BenchSettings, seed: int) -> EpisodeResult:
    """One HARPS trial for the benchmark: the planner, the per-second filter and a truthful simulated answerer.

    Every decision offers the top-K questions of the current belief; the answer comes from the
    true state with the scenario's true accuracy and availability. (The full mission loop, with
    predictive planning, sketches arriving and statements, is harps.core.mission.session.)
    """
    rngs = spawn_streams(seed)
    scenario = model.scenario
    world = World(scenario, rngs["world"])
    belief = ParticleBelief.from_model(model, settings.particles, rngs["filter"])
    tracker = TargetFilter(model)
    human = scenario.human
    planner.reset()
    planner.set_model(model)
    decisions: list[DecisionRecord] = []
    updates: list[float] = []
    discounted = total = 0.0
    terminated = False
    for _ in range(settings.max_steps):
        offered = select_questions(model, belief)
        if offered != model.offered:
            model = model.with_offered(offered)
            planner.set_model(model)
            tracker.model = model
        action, info = planner.plan(belief, rngs["planner"])
        parts = model.parts(action, world.drone_node)
        answer = NULL
        reward = scenario.reward.no_question
        if parts.question_id is not None:
            answer = world.answer(model.codebook, parts.question_id, human.accuracy, human.availability)
            belief, _ = tracker.fuse_answer(belief, parts.question_id, answer, rngs["filter"])
            reward = scenario.reward.question
        start = world.time
        flight = world.fly_to(parts.destination)
        if flight.captured:
            reward += scenario.reward.capture * scenario.reward.discount_per_s ** flight.elapsed
        discounted += scenario.reward.discount_per_s**start * reward
        total += reward
        reading = int(flight.readings.max()) if len(flight.readings) else 0
        decisions.append(DecisionRecord(action, observation(reading, answer), reward, info, np.empty(0)))
        if flight.captured or flight.timed_out:
            terminated = flight.captured
            break
        t0 = time.perf_counter()
        belief, reports = tracker.observe_flight(belief, flight, rngs["filter"])
        if reports:
            updates.extend([(time.perf_counter() - t0) / len(reports)] * len(reports))
        planner.advance(action, observation(reading, answer))
    return EpisodeResult(discounted, total, terminated, decisions, updates)
