"""Deterministic consoles for the Pilot and snapshot tests (one factory, like the CLI's)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

from harps.console.app import HarpsApp, create_app
from harps.console.controller import ConsoleSession
from harps.core.mission.modes import Mode
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, run_trial
from harps.core.planning.decision_maker import LIVE_PLANNER

QUICK = {"simulations": 300, "particles": 2000}
"""A small planning budget: the tests are about the console, not play quality."""


def console_app(
    log: Path,
    *,
    seed: int = 1,
    mode: Mode = "both",
    flight_time_s: float | None = None,
    clock: Literal["wall", "manual"] = "manual",
    speed: float = 1.0,
) -> HarpsApp:
    """The default scenario's console on a manual clock, wall-clock figures hidden, log start 0."""
    session = SessionConfig(mode=mode, human="operator", planner=LIVE_PLANNER).with_budget(**QUICK)
    spec = TrialSpec(seed=seed, session=session)
    scenario = spec.load()
    if flight_time_s is not None:
        scenario = dataclasses.replace(scenario, drone=dataclasses.replace(scenario.drone, flight_time_s=flight_time_s))
    return create_app(scenario, spec, log, clock=clock, speed=speed, start_ns=0, show_wall_times=False)


async def type_line(pilot, text: str) -> None:
    """Type ``text`` into the focused input and press Enter."""
    await pilot.press(*[("space" if ch == " " else ch) for ch in text], "enter")
    await pilot.pause()


def sample_logs(folder: Path, *, label: str = "Pond", console_seconds: float = 40) -> tuple[Path, Path]:
    """Two small logs for tests that read logs: a headless trial with the simulated operator
    (``sim.mcap``, seed 3) and a console session (``console.mcap``, seed 2) in which the operator
    sketches ``label`` and states that the target is not north of it."""
    sim = folder / "sim.mcap"
    run_trial(TrialSpec(seed=3, session=SessionConfig().with_budget(**QUICK)), sim)
    spec = TrialSpec(seed=2, session=SessionConfig(human="operator").with_budget(**QUICK))
    console = folder / "console.mcap"
    live = ConsoleSession(spec.load(), spec, console, start_ns=0)
    for line in (f"sketch {label} 215,330 300,300 330,230 240,190", f"target is not north of {label}"):
        reply = live.execute(line)
        assert reply.ok, reply.message
    live.run_for(console_seconds)
    live.close()
    return sim, console
