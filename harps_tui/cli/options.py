"""Options more than one subcommand takes: their types and their help, from the configurations'
own defaults, so every subcommand says the same about the same option."""

from __future__ import annotations

import math

from harps.cli.arguments import typed
from harps.core.domain.scenario import ASSUMED_HIGH, ASSUMED_LOW
from harps.core.mission.pacing import MAX_SPEED

clock_speed = typed(
    float, lambda v: math.isfinite(v) and 0 < v <= MAX_SPEED, f"a speed above 0 and at most {MAX_SPEED:g}"
)
"""Simulated seconds per wall second, as the console's ``speed`` command takes them."""

assumed_probability = typed(
    float, lambda v: ASSUMED_LOW <= v <= ASSUMED_HIGH, f"a number between {ASSUMED_LOW:g} and {ASSUMED_HIGH:g}"
)
"""An accuracy or availability the robot may assume (never 0 or 1: no answer may rule a state out)."""


def modes() -> tuple[str, ...]:
    """The session modes, ``both`` (the default) first."""
    from harps.core.mission.modes import MODES

    return tuple(reversed(MODES))


def sims_help() -> str:
    """Help of ``--sims`` in the batch commands."""
    from harps.core.mission.session import SessionConfig

    return f"simulations per decision (default {SessionConfig().simulations})"


def particles_help() -> str:
    """Help of ``--particles``."""
    from harps.core.mission.session import SessionConfig

    return f"belief particles (default {SessionConfig().particles})"


def tie_break_help() -> str:
    """Help of ``--tie-break``."""
    from harps.core.mission.session import SessionConfig

    return (
        f"how a search chooses among moves its returns cannot tell apart (default {SessionConfig().tie_break}):"
        " sighting, the flight that would see the belief's target most; centroid, the move ending nearest"
        " the belief's mean; none, the highest mean return"
    )
