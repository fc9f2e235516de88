"""``harps`` / ``harps tui``: a live session at the operator console, logged to ``logs/``."""

from __future__ import annotations

import argparse
import secrets
import sys
import time

from harps.cli.arguments import UsageError, non_negative_int, particles, positive_int
from harps.cli.options import clock_speed, modes, particles_help
from harps.cli.output import prepare_output_file
from harps.core.errors import HarpsError
from harps.core.mission.pacing import MAX_SPEED
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, default_console_log
from harps.core.printable import visible

NAME = "tui"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps tui`` and its options (plain ``harps`` is the same)."""
    from harps.core.planning.decision_maker import LIVE_PLANNER, PLANNERS

    tui = sub.add_parser(NAME, help="the operator console (default)")
    tui.add_argument("--scenario", metavar="PATH", help="scenario TOML file (default: the embedded scenario)")
    tui.add_argument("--seed", type=non_negative_int, default=None, help="random seed")
    tui.add_argument("--mode", choices=modes(), default="both", help="what the operator may do")
    tui.add_argument(
        "--speed",
        type=clock_speed,
        default=1.0,
        help=f"simulated seconds per wall second (default 1, at most {MAX_SPEED:g})",
    )
    tui.add_argument("--log-dir", metavar="DIR", default="logs", help="folder for the session log (default logs)")
    tui.add_argument(
        "--planner",
        choices=PLANNERS,
        default=LIVE_PLANNER,
        help=f"default {LIVE_PLANNER}: plan the next decision while the action flies, for as long as it takes",
    )
    tui.add_argument(
        "--sims",
        type=positive_int,
        default=None,
        help=f"at most this many simulations per decision (default: as many as the action's wall time allows,"
        f" at least {SessionConfig().simulations})",
    )
    tui.add_argument("--particles", type=particles, default=None, help=particles_help())


def console_spec(args: argparse.Namespace) -> TrialSpec:
    """The session the command line asks for (a person at the console is the human).

    The console plans for as long as each action takes; its simulation budget is the floor of
    that: the batch budget, or ``--sims`` when that is lower (``--sims`` caps the planning).
    """
    seed = args.seed if args.seed is not None else secrets.randbelow(1_000_000)
    try:
        config = SessionConfig(mode=args.mode, human="operator", planner=args.planner)
        floor = None if args.sims is None else min(args.sims, config.simulations)
        config = config.with_budget(simulations=floor, particles=args.particles)
    except HarpsError as exc:
        raise UsageError(f"harps tui: {exc}") from None
    return TrialSpec(seed=seed, session=config, scenario=args.scenario or "default")


def run(args: argparse.Namespace) -> int:
    """Open the console; returns the exit code once the operator quits (or the terminal hangs up)."""
    from harps.console.app import create_app

    spec = console_spec(args)
    try:
        scenario = spec.load()
    except (HarpsError, OSError) as exc:
        raise UsageError(f"harps tui: {exc}") from None
    start_ns = time.time_ns()
    path = default_console_log(args.log_dir, spec.seed, start_ns)
    prepare_output_file(path)
    # A line before the first paint: building the session and the screen takes seconds, more on a first start.
    sys.stderr.write(visible(f"harps: starting the console, seed {spec.seed}, log {path}") + "\n")
    sys.stderr.flush()
    app = create_app(scenario, spec, path, speed=args.speed, start_ns=start_ns, sims_cap=args.sims)
    try:
        app.run()
    finally:
        app.live.close()
    ended = app.live.ended
    outcome = "no result" if ended is None else (f"captured at {ended.t:.0f} s" if ended.captured else ended.reason)
    sys.stderr.write(visible(f"harps: session seed {spec.seed}: {outcome}; log {path}") + "\n")
    return 0
