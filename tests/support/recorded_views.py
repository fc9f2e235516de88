"""Recorded console views and a recorded log: fixed screen state for the snapshot tests.

A snapshot drawn from a live seeded trial repaints whenever the planner or the filter changes,
though the console did not. These fixtures hold what the screen reads (one
:class:`~harps.console.controller.ConsoleView` each), recorded once from a seeded session; a
snapshot test shows a recorded view on a console that never steps, so only a change of the
console repaints it. ``python -m tests.support.recorded_views`` records them again, after a
change of the view's fields or of what the recording sessions do.
"""

from __future__ import annotations

import asyncio
import dataclasses
import pickle
import sys
import tempfile
from pathlib import Path

from harps.console.app import HarpsApp
from harps.console.controller import ConsoleView
from tests.support.console_apps import console_app, type_line
from tests.support.paths import REPOSITORY

FIXTURES = REPOSITORY / "tests" / "console" / "fixtures"
"""Where the recorded views are kept."""
REPLAY_LOG = REPOSITORY / "tests" / "replay" / "fixtures" / "sim-seed3.mcap"
"""A short seeded trial's log (45 s, a sketch, a statement, questions) for the replay's snapshot."""

STEADY = ("sketch Pond 215,330 300,300 330,230 240,190", "target is not north of Pond")
"""What the operator does before the steady view: a sketch and a statement, then 12 s, then camera 2."""


def load_view(name: str) -> ConsoleView:
    """The recorded view ``name``."""
    view: ConsoleView = pickle.loads((FIXTURES / f"{name}.pickle").read_bytes())
    return view


def recorded_app(log: Path, name: str, *, flight_time_s: float | None = None) -> HarpsApp:
    """A console showing the recorded view ``name``: built like the tests' other consoles, on a
    manual clock that the snapshot never steps."""
    app = console_app(log, flight_time_s=flight_time_s)
    app.live._view = load_view(name)
    return app


async def _record(name: str, seconds: tuple[int, int], flight_time_s: float | None) -> ConsoleView:
    with tempfile.TemporaryDirectory() as tmp:
        app = console_app(Path(tmp) / "r.mcap", flight_time_s=flight_time_s)
        async with app.run_test(size=(160, 50)) as pilot:
            for line in STEADY:
                await type_line(pilot, line)
            app.step_seconds(seconds[0])
            await type_line(pilot, "cam 2")
            if seconds[1]:
                app.step_seconds(seconds[1])
            await pilot.pause()
            view = app.live.view
        app.live.close()
    return dataclasses.replace(view)


def record_replay_log() -> None:
    """The replay's log: seed 3 with the simulated operator, flown for 45 s at the tests' budget."""
    from harps.core.mission.session import SessionConfig
    from harps.core.mission.trial import TrialSpec, run_trial
    from tests.support.console_apps import QUICK

    spec = TrialSpec(seed=3, session=SessionConfig().with_budget(**QUICK))
    scenario = spec.load()
    scenario = dataclasses.replace(scenario, drone=dataclasses.replace(scenario.drone, flight_time_s=45.0))
    REPLAY_LOG.parent.mkdir(parents=True, exist_ok=True)
    run_trial(spec, REPLAY_LOG, scenario=scenario)


def record_all() -> None:
    """Record every fixture the snapshot tests use."""
    record_replay_log()
    FIXTURES.mkdir(parents=True, exist_ok=True)
    for name, seconds, flight in (("steady", (12, 0), None), ("mission-over", (12, 60), 60.0)):
        view = asyncio.run(_record(name, seconds, flight))
        (FIXTURES / f"{name}.pickle").write_bytes(pickle.dumps(view, protocol=5))
        print(f"recorded {name}: t = {view.t:.0f} s, finished {view.finished}", file=sys.stderr)


if __name__ == "__main__":
    record_all()
