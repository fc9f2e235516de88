"""The paper's simulated studies (section V) and our sketch-count question, as arms of trial specs.

A study is a set of arms; every arm plays the same trial seeds (a paired design: trial i of
every arm has seed ``first_seed + i``, so the arms meet the same targets and starts). Each arm
is a :class:`~harps.core.mission.trial.TrialSpec` template. ``control`` names the arm the others are tested
against; ``layout`` says how the report draws it: bars, a true x assumed heatmap, or a curve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from harps.core.mission.modes import Mode
from harps.core.mission.policies import PolicyName
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec
from harps.core.planning.decision_maker import PlannerKind, TieBreakName
from harps.core.sim.human import SimulatedHumanConfig

TUNING_SEEDS = range(1, 10_000)
"""Seeds every setting was chosen on (the planner's defaults, the rollout, the budget)."""
EVALUATION_FIRST_SEED = 10_001
"""Where studies start by default: every reported figure is on seeds no setting was tuned on."""

GRID = (0.3, 0.5, 0.7, 0.9, 0.95)
"""True and assumed accuracy / availability values of the paper's grids."""
SKETCH_INTERVALS = (15.0, 30.0, 60.0, 120.0)
SKETCH_COUNTS = tuple(range(1, 15))
UNRECORDED: dict[str, Any] = {"tie_break": "none"}
"""What a study folder's trials were played with where its settings record predates a setting
(the record has no such key): the value in force before the setting was recorded."""


@dataclass(frozen=True)
class StudySettings:
    """What the command line may change in every arm."""

    simulations: int | None = None
    """POMCP simulations per decision; None keeps the mission's default (:class:`SessionConfig`)."""
    particles: int | None = None
    """Belief particles; None keeps the mission's default."""
    scenario: str = "default"
    """Scenario name or path."""
    close_search: bool = True
    """Search a concentrated belief with the deeper tree (:class:`SessionConfig`'s ``close_search``);
    False searches it like any other in every arm."""
    tie_break: TieBreakName = SessionConfig.tie_break
    """How every planned arm's searches break the ties their returns cannot resolve
    (:class:`SessionConfig`'s ``tie_break``)."""

    def played(self) -> dict[str, Any]:
        """The settings as the arms play them: a budget left to the mission is its default's value
        (so ``--sims 2000`` and no ``--sims`` are the same settings)."""
        mission = SessionConfig()
        return {
            "simulations": mission.search.simulations if self.simulations is None else self.simulations,
            "particles": mission.particles if self.particles is None else self.particles,
            "scenario": self.scenario,
            "close_search": self.close_search,
            "tie_break": self.tie_break,
        }


@dataclass(frozen=True)
class Arm:
    """One condition of a study."""

    name: str
    """Short, unique, file-name safe (also the folder of its trials)."""
    spec: TrialSpec
    """The trial template; the seed is set per trial."""
    params: dict[str, Any] = field(default_factory=dict)
    """The values that define the arm (for tables and plots), e.g. {"true": 0.7, "assumed": 0.9}."""
    control: str | None = None
    """The arm this one is tested against; None for the study's control."""


@dataclass(frozen=True)
class Study:
    """A named set of arms over shared seeds."""

    name: str
    description: str
    arms: tuple[Arm, ...]
    default_trials: int
    """Trials per arm unless told otherwise (the paper's N where it gave one)."""
    control: str
    """The arm the others are compared with."""
    layout: Literal["bars", "heatmap", "curve"] = "bars"
    x_label: str = ""
    """For curves: what the arms vary."""
    paper: dict[str, float] = field(default_factory=dict)
    """The paper's capture rates per arm, where it reports them."""
    alone: str | None = None
    """The arm of the robot alone with its planner, which the baselines are measured against
    (None when the study has none: the baselines are then tested against ``control``)."""

    def control_of(self, arm: Arm) -> str:
        """The name of the arm ``arm`` is tested against."""
        return arm.control or self.control

    def arm(self, name: str) -> Arm:
        """The arm called ``name``."""
        for a in self.arms:
            if a.name == name:
                return a
        raise KeyError(f"study {self.name!r} has no arm {name!r}; arms: {', '.join(a.name for a in self.arms)}")


def _spec(
    settings: StudySettings,
    human: Literal["sim", "none"] = "sim",
    mode: Mode = "both",
    planner: PlannerKind = SessionConfig.planner,
    human_model: SimulatedHumanConfig | None = None,
    assumed_accuracy: float | None = None,
    assumed_availability: float | None = None,
    policy: PolicyName = "pomcp",
) -> TrialSpec:
    session = SessionConfig(
        mode=mode,
        human=human,
        planner=planner,
        policy=policy,
        human_model=human_model or SimulatedHumanConfig(),
        tie_break=settings.tie_break,
    )
    session = session.with_budget(simulations=settings.simulations, particles=settings.particles)
    if not settings.close_search:
        session = replace(session, close_search=None)
    return TrialSpec(
        seed=0,
        session=session,
        scenario=settings.scenario,
        assumed_accuracy=assumed_accuracy,
        assumed_availability=assumed_availability,
    )


def _human(s: StudySettings) -> Study:
    return Study(
        "human",
        "A simulated operator (accuracy = availability = 0.9) against the robot alone (paper Table I).",
        (Arm("human", _spec(s), {"human": "sim"}), Arm("none", _spec(s, human="none"), {"human": "none"})),
        default_trials=250,
        control="none",
        paper={"human": 0.82, "none": 0.63},
        alone="none",
    )


def _predictive(s: StudySettings) -> Study:
    return Study(
        "predictive",
        "The paper's predictive tree planning against its blind baseline, with the simulated operator and "
        "with the robot alone; and re-planning once the observation is in (the default) against predictive.",
        (
            Arm("predictive", _spec(s, planner="predictive"), {"planner": "predictive", "human": "sim"}),
            Arm("blind", _spec(s, planner="blind"), {"planner": "blind", "human": "sim"}),
            Arm(
                "predictive-alone",
                _spec(s, human="none", planner="predictive"),
                {"planner": "predictive", "human": "none"},
                control="blind-alone",
            ),
            Arm("blind-alone", _spec(s, human="none", planner="blind"), {"planner": "blind", "human": "none"}),
            Arm(
                "replan",
                _spec(s, planner="replan"),
                {"planner": "replan", "human": "sim"},
                control="predictive",
            ),
            Arm(
                "replan-alone",
                _spec(s, human="none", planner="replan"),
                {"planner": "replan", "human": "none"},
                control="predictive-alone",
            ),
        ),
        default_trials=250,
        control="blind",
        paper={"predictive": 0.85, "blind": 0.76},
        alone="replan-alone",
    )


def _grid(s: StudySettings, what: Literal["accuracy", "availability"]) -> Study:
    arms = [Arm("none", _spec(s, human="none"), {"true": None, "assumed": None})]
    for true in GRID:
        for assumed in GRID:
            if what == "accuracy":
                model = SimulatedHumanConfig(accuracy=true)
                spec = _spec(s, human_model=model, assumed_accuracy=assumed)
            else:
                model = SimulatedHumanConfig(availability=true)
                spec = _spec(s, human_model=model, assumed_availability=assumed)
            arms.append(
                Arm(
                    f"true{true:g}-assumed{assumed:g}",
                    spec,
                    {"true": true, "assumed": assumed},
                )
            )
    return Study(
        what,
        f"True x assumed operator {what} over {', '.join(f'{v:g}' for v in GRID)} "
        f"(paper Fig. {5 if what == 'accuracy' else 6}); "
        "the robot alone for reference.",
        tuple(arms),
        default_trials=50,
        control="none",
        layout="heatmap",
        alone="none",
    )


def _sketch_rate(s: StudySettings) -> Study:
    arms = [
        Arm(f"every{v:g}s", _spec(s, human_model=SimulatedHumanConfig(sketch_interval_s=v)), {"interval_s": v})
        for v in SKETCH_INTERVALS
    ]
    arms.append(
        Arm("no-sketches", _spec(s, human_model=SimulatedHumanConfig(sketch_interval_s=None)), {"interval_s": None})
    )
    return Study(
        "sketch-rate",
        "Mean seconds between sketches, and none (paper Fig. 7).",
        tuple(arms),
        default_trials=50,
        control="no-sketches",
        layout="curve",
        x_label="mean seconds between sketches",
    )


def _modes(s: StudySettings) -> Study:
    arms = tuple(Arm(m, _spec(s, mode=m), {"mode": m}) for m in ("robot", "active", "passive", "both"))
    return Study(
        "modes",
        "What the operator may do: nothing, answer, volunteer, or both (paper section VI's modes).",
        arms,
        default_trials=50,
        control="robot",
        alone="robot",
    )


def _sketch_count(s: StudySettings) -> Study:
    arms = tuple(
        Arm(
            f"{k}-sketches",
            _spec(s, human_model=SimulatedHumanConfig(sketch_interval_s=15.0, max_sketches=k, extra_areas=True)),
            {"sketches": k},
        )
        for k in SKETCH_COUNTS
    )
    return Study(
        "sketch-count",
        "1 to 14 sketches, one every 15 s on average (the paper's H2: its planner fell as "
        "sketches multiplied the action space; ours offers the top-K questions only).",
        arms,
        default_trials=30,
        control="1-sketches",
        layout="curve",
        x_label="sketches drawn",
    )


BASELINES: tuple[PolicyName, ...] = ("random", "heuristic", "clairvoyant")
"""The baseline arms every study carries, the robot alone: a random walk, a belief follower, and
a clairvoyant that knows the target's path (an upper bound; :mod:`harps.core.mission.policies`)."""


def with_baselines(study: Study, settings: StudySettings) -> Study:
    """``study`` with an arm for each baseline policy (``params`` {"policy": name}), each tested
    against the study's robot alone where it has one."""
    extra = tuple(
        Arm(name, _spec(settings, human="none", policy=name), {"policy": name}, control=study.alone)
        for name in BASELINES
    )
    return replace(study, arms=study.arms + extra)


STUDIES: dict[str, Callable[[StudySettings], Study]] = {
    "human": _human,
    "predictive": _predictive,
    "accuracy": lambda s: _grid(s, "accuracy"),
    "availability": lambda s: _grid(s, "availability"),
    "sketch-rate": _sketch_rate,
    "modes": _modes,
    "sketch-count": _sketch_count,
}
"""Every study ``harps study NAME`` runs."""


def make_study(name: str, settings: StudySettings | None = None) -> Study:
    """The study called ``name``; KeyError listing the known ones otherwise."""
    try:
        build = STUDIES[name]
    except KeyError:
        raise KeyError(f"no study called {name!r}; studies: {', '.join(STUDIES)}") from None
    settings = settings or StudySettings()
    return with_baselines(build(settings), settings)
