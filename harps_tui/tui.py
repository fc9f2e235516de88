"""``harps`` / ``harps tui``: a live session at the operator console, logged to ``logs/``."""

from __future__ import annotations

import argparse
import secrets
import sys
import time

from harps.core.errors import HarpsError
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec
from harps.core.printable import visible
from harps.live import default_console_log
from harps.output import prepare_output_file


def console_spec(args: argparse.Namespace, usage_error: type[Exception]) -> TrialSpec:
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
        raise usage_error(f"harps tui: {exc}") from None
    return TrialSpec(seed=seed, session=config, scenario=args.scenario or "default")


def run_tui(args: argparse.Namespace, usage_error: type[Exception]) -> int:
    """Open the console; returns the exit code once the operator quits (or the terminal hangs up)."""
    from harps.app import create_app

    spec = console_spec(args, usage_error)
    try:
        scenario = spec.load()
    except (HarpsError, OSError) as exc:
        raise usage_error(f"harps tui: {exc}") from None
    start_ns = time.time_ns()
    path = default_console_log(args.log_dir, spec.seed, start_ns)
    prepare_output_file(path)
    app = create_app(scenario, spec, path, speed=args.speed, start_ns=start_ns, sims_cap=args.sims)
    try:
        app.run()
    finally:
        app.live.close()
    ended = app.live.ended
    outcome = "no result" if ended is None else (f"captured at {ended.t:.0f} s" if ended.captured else ended.reason)
    sys.stderr.write(visible(f"harps: session seed {spec.seed}: {outcome}; log {path}") + "\n")
    return 0
