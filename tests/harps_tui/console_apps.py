"""Deterministic consoles for the Pilot and snapshot tests (one factory, like the CLI's)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from core.session import SessionConfig
from core.trial import TrialSpec
from harps_tui.app import HarpsApp, create_app

QUICK = dict(simulations=300, particles=2000)
"""A small planning budget: the tests are about the console, not play quality."""


def console_app(log: Path, *, seed: int = 1, mode: str = "both", flight_time_s: float | None = None,
                clock: str = "manual", speed: float = 1.0) -> HarpsApp:
    """The default scenario's console on a manual clock, wall-clock figures hidden, log start 0."""
    spec = TrialSpec(seed=seed, session=SessionConfig(mode=mode, human="operator", **QUICK))  # type: ignore[arg-type]
    scenario = spec.load()
    if flight_time_s is not None:
        scenario = dataclasses.replace(scenario, drone=dataclasses.replace(scenario.drone, flight_time_s=flight_time_s))
    return create_app(scenario, spec, log, clock=clock, speed=speed, start_ns=0, show_wall_times=False)  # type: ignore[arg-type]


async def type_line(pilot, text: str) -> None:  # noqa: ANN001 - textual Pilot
    """Type ``text`` into the focused input and press Enter."""
    await pilot.press(*[("space" if ch == " " else ch) for ch in text], "enter")
    await pilot.pause()
