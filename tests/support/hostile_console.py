"""``python -m tests.support.hostile_console LOG``: the live console on the default scenario with
:data:`tests.support.hostile_text.HOSTILE` after the scenario's, every region's and every camera's name.

Scenario files refuse such names; this scenario is made in memory, past that check, so the
pseudo-terminal test sees what the console itself does with a name that carries escapes.
"""

from __future__ import annotations

import dataclasses
import sys

from harps.console.app import create_app
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec
from harps.core.planning.decision_maker import LIVE_PLANNER
from tests.support.hostile_text import HOSTILE


def main(log: str) -> None:
    """Run the console, logging to ``log``, until the operator quits."""
    spec = TrialSpec(seed=5, session=SessionConfig(human="operator", planner=LIVE_PLANNER))
    scenario = spec.load()
    scenario = dataclasses.replace(
        scenario,
        name=f"{scenario.name}{HOSTILE}",
        regions=tuple(dataclasses.replace(r, name=f"{r.name}{HOSTILE}") for r in scenario.regions),
        cameras=tuple(dataclasses.replace(c, name=f"{c.name}{HOSTILE}") for c in scenario.cameras),
    )
    app = create_app(scenario, spec, log)
    try:
        app.run()
    finally:
        app.live.close()


if __name__ == "__main__":
    main(sys.argv[1])
