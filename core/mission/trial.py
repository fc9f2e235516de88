"""One headless trial into one log file: what ``harps sim`` runs, and every trial of a study.

A :class:`TrialSpec` is everything that decides a trial (picklable, so a process pool or a Dask
worker can run it); :func:`run_trial` builds the session, logs every event and returns the
summary. The same spec always gives the same trial.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harps.core.domain.scenario import Scenario, load_scenario, validate
from harps.core.mission.events import BeliefSummary, Event, Truth
from harps.core.mission.recording import Recorder
from harps.core.mission.session import Session, SessionConfig
from harps.core.provenance import software_versions


@dataclass(frozen=True)
class TrialSpec:
    """What decides a trial."""

    seed: int = 0
    """The session seed (world, human, filter and planner streams)."""
    session: SessionConfig = field(default_factory=SessionConfig)
    """Who takes part and how the robot plans."""
    scenario: str = "default"
    """An embedded scenario's name or a TOML path (what :func:`load_scenario` takes)."""
    assumed_accuracy: float | None = None
    """The human accuracy the robot assumes; None keeps the scenario's."""
    assumed_availability: float | None = None
    """The human availability the robot assumes; None keeps the scenario's."""

    def load(self) -> Scenario:
        """The scenario with the robot's assumptions applied."""
        scenario = load_scenario(self.scenario)
        changes = {}
        if self.assumed_accuracy is not None:
            changes["assumed_accuracy"] = float(self.assumed_accuracy)
        if self.assumed_availability is not None:
            changes["assumed_availability"] = float(self.assumed_availability)
        if changes:
            scenario = dataclasses.replace(scenario, human=dataclasses.replace(scenario.human, **changes))
            validate(scenario)
        return scenario

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (for logs and result tables)."""
        return dataclasses.asdict(self)


def default_console_log(log_dir: str | Path, seed: int, start_ns: int) -> Path:
    """``<dir>/session-<UTC start>-seed<N>.mcap``: start time and seed name the session."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(start_ns / 1e9))
    return Path(log_dir) / f"session-{stamp}-seed{seed}.mcap"


def session_metadata(spec: TrialSpec, scenario: Scenario) -> dict[str, Any]:
    """The log's metadata record for a session of ``spec`` (scenario, seed, configuration, versions)."""
    return {
        "scenario": spec.scenario,
        "scenario_name": scenario.name,
        "seed": str(spec.seed),
        "mode": spec.session.mode,
        "human": spec.session.human,
        "planner": spec.session.planner,
        "config": {
            **spec.session.to_dict(),
            "assumed_accuracy": scenario.human.assumed_accuracy,
            "assumed_availability": scenario.human.assumed_availability,
            "reference_scale_m": scenario.human.reference_scale_m,
            "reference_any": scenario.human.reference_any,
            "flight_time_s": scenario.drone.flight_time_s,
        },
        "versions": software_versions(),
    }


BELIEF_ERROR_EVERY_S = 10.0
"""Simulated seconds between two samples of a trial's belief error (``belief_error_m``)."""


class BeliefErrorSampler:
    """The distance from the belief's mean to the true target at t = 0, 10, 20, ... s of a trial
    (the first second's belief update at or after each), for the study's belief-error plot
    without reading the logs back."""

    def __init__(self, every_s: float = BELIEF_ERROR_EVERY_S) -> None:
        self.every_s = float(every_s)
        self.samples: list[float] = []
        self._truth: Truth | None = None

    def see(self, event: Event) -> None:
        """Take one event of the trial (a second's truth comes just before its belief update)."""
        if isinstance(event, Truth):
            self._truth = event
        elif (
            isinstance(event, BeliefSummary)
            and event.update == "second"
            and self._truth is not None
            and self._truth.t == event.t
        ):
            while event.t >= len(self.samples) * self.every_s:
                self.samples.append(
                    math.hypot(event.mean_x - self._truth.target_x, event.mean_y - self._truth.target_y)
                )


@dataclass(frozen=True)
class TrialSummary:
    """What one headless trial came to: the contract of ``harps sim --json`` and of a study's results."""

    captured: bool
    """Whether the drone captured the target."""
    time_to_capture_s: float | None
    """Simulated seconds to the capture; None when not captured."""
    first_sighting_s: float | None
    """When the drone's sensor first detected or captured the target; None when never."""
    reason: str | None
    """How the trial ended: "capture", "timeout" or "stopped"."""
    duration_s: float
    """Simulated seconds the trial lasted."""
    decisions: int
    """Decisions made (one per action)."""
    questions: int
    """Questions the robot asked."""
    answers: int
    """Questions answered yes or no."""
    statements: int
    """Statements the operator volunteered."""
    sketches: int
    """Sketches the operator added."""
    seed: int
    """The session seed."""
    mode: str
    """What the operator could do (both, active, passive, robot)."""
    human: str
    """Who the operator was: "sim", "none" or "operator"."""
    planner: str
    """How the robot planned (predictive, blind, replan)."""
    policy: str
    """Who decided: "pomcp" or a baseline."""
    file: str
    """The trial's log."""
    wall_s: float
    """Wall-clock seconds the trial took."""
    simulations: int
    """Simulations over every search of the trial."""
    planning_s: float
    """Wall-clock seconds over every search of the trial."""
    belief_error_m: tuple[float, ...]
    """The belief's error every :data:`BELIEF_ERROR_EVERY_S` (:class:`BeliefErrorSampler`)."""

    TIMINGS = ("wall_s", "planning_s")
    """The wall-clock fields: left out where the same trial must give the same summary."""

    def to_json(self, *, timings: bool = True) -> dict[str, Any]:
        """JSON-ready form, in field order; without the wall-clock figures when ``timings`` is False."""
        fields = dataclasses.asdict(self)
        fields["belief_error_m"] = list(self.belief_error_m)
        return {k: v for k, v in fields.items() if timings or k not in self.TIMINGS}


def run_trial(
    spec: TrialSpec,
    path: str | Path,
    *,
    scenario: Scenario | None = None,
    on_second: Callable[[float], None] | None = None,
    stop: threading.Event | None = None,
) -> TrialSummary:
    """Play the trial, log it to ``path`` (MCAP) and return its summary.

    ``scenario`` is ``spec.load()`` when the caller has loaded it already (it is loaded here
    otherwise). ``on_second(t)`` is told the simulated time after every step (progress bars);
    once ``stop`` is set the trial ends as "stopped" and the log is finished, a search under way
    ending after its current batch (milliseconds) rather than its simulation budget.
    """
    scenario = spec.load() if scenario is None else scenario
    session = Session(scenario, spec.session, seed=spec.seed, cancel=stop)
    t0 = time.perf_counter()
    errors = BeliefErrorSampler()
    with Recorder(
        path,
        session_metadata(spec, scenario),
        time.time_ns(),
        roads=(scenario.node_array, scenario.edge_array),
        cone=(scenario.sensor.cone_deg, scenario.sensor.detect_m),
    ) as log:
        while not session.finished:
            if stop is not None and stop.is_set():
                for event in session.stop():
                    log.write(event)
                break
            for event in session.step():
                log.write(event)
                errors.see(event)
            if on_second is not None:
                on_second(session.time)
    searches = session.planning.searches
    return TrialSummary(
        **session.summary(),
        file=str(path),
        wall_s=time.perf_counter() - t0,
        simulations=sum(s.simulations for s in searches),
        planning_s=sum(s.seconds for s in searches),
        belief_error_m=tuple(errors.samples),
    )
