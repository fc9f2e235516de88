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

from core.belief import BootstrapFilter, ParticleBelief, systematic_resample
from core.episode import run_episode
from core.generative import GenerativeModel
from core.pomcp import POMCP, PlannerConfig
from core.problems.rocksample import RockSample
from core.problems.tiger import Tiger

@dataclass(frozen=True)
class BenchSettings:
    """What one benchmark run does."""

    problem: str = "rocksample"
    """Which problem: tiger or rocksample (harps arrives with the HARPS model)."""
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
    max_depth: int = 90
    """Maximum simulation depth."""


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
    """Mean wall-clock time of one belief update."""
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
    "tiger": {"exploration": 110.0, "backup": "max"},
    "rocksample": {"exploration": 20.0, "backup": "mean"},
}
"""Planner settings per problem when none are given (why: README, Benchmarks). The Tiger
constant is its reward span; RockSample's is the span of a sample's reward. Tiger uses max
backups: with mean backups 1000 simulations are too few to see that listening pays."""


def make_problem(name: str) -> GenerativeModel:
    """The model of a validation problem by name."""
    if name == "tiger":
        return Tiger()
    if name == "rocksample":
        return RockSample()
    raise ValueError(f"unknown problem {name!r}; choose one of: tiger, rocksample")


def warm_up(model: GenerativeModel, planner: POMCP) -> float:
    """Compile (or load from numba's cache) every kernel the episodes use; return the seconds taken."""
    t0 = time.perf_counter()
    planner.warm_up()
    rng = np.random.default_rng(0)
    belief = ParticleBelief.from_model(model, 8, rng)
    BootstrapFilter(model).update(belief, 0, 0, rng)
    systematic_resample(belief, rng)
    return time.perf_counter() - t0


def run_bench(settings: BenchSettings, progress: Callable[[int, int], None] | None = None) -> BenchResult:
    """Play ``settings.episodes`` episodes and measure; ``progress(done, total)`` after each episode."""
    model = make_problem(settings.problem)
    defaults = DEFAULT_PLANNERS[settings.problem]
    exploration = defaults["exploration"] if settings.exploration is None else settings.exploration
    backup = defaults["backup"] if settings.backup is None else settings.backup
    planner = POMCP(
        model,
        PlannerConfig(
            simulations=settings.simulations, exploration=exploration, backup=backup, max_depth=settings.max_depth
        ),
    )
    warmup = warm_up(model, planner)
    returns: list[float] = []
    decision_s: list[float] = []
    update_s: list[float] = []
    sims = 0
    steps = 0
    for e in range(settings.episodes):
        result = run_episode(
            model, planner, seed=settings.seed + e, particles=settings.particles, max_steps=settings.max_steps
        )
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
        settings={**asdict(settings), "exploration": exploration, "backup": backup},
    )
