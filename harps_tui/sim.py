"""``harps sim``: one headless trial with a simulated human (or none), logged to MCAP.

The trial runs as fast as the CPU allows; a progress bar on stderr shows the simulated time.
The last stdout line with ``--json`` is the trial's summary; it is the same for the same seed
and settings, file name included (the default name is derived from them, not from the clock).
SIGTERM and SIGHUP end the trial as "stopped" and finish the log before exiting.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import signal
import time
from pathlib import Path
from types import FrameType

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn

from core.config import ConfigError
from core.human import SimulatedHumanConfig
from core.recording import Recorder, versions
from core.scenario import load_scenario
from core.session import Session, SessionConfig


class _Stopped(Exception):
    """A signal asked the trial to end."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stopped(signum: int, _frame: FrameType | None) -> None:
    raise _Stopped(signum)


def session_config(args: argparse.Namespace) -> SessionConfig:
    """The session settings the command line asks for (defaults from :class:`SessionConfig`)."""
    base = SessionConfig()
    human_model = base.human_model
    changes = {}
    if args.accuracy is not None:
        changes["accuracy"] = args.accuracy
    if args.availability is not None:
        changes["availability"] = args.availability
    if args.sketch_interval is not None:
        changes["sketch_interval_s"] = args.sketch_interval
    human_model = dataclasses.replace(human_model, **changes)
    return SessionConfig(
        mode=args.mode, human=args.human, planner=args.planner,
        simulations=args.sims if args.sims is not None else base.simulations,
        particles=args.particles if args.particles is not None else base.particles,
        human_model=human_model,
    )


def default_log_path(config: SessionConfig, scenario_ref: str, seed: int, assumed_accuracy: float | None) -> Path:
    """``logs/sim-seed<N>-<hash of the settings>.mcap``: the same trial always gets the same name."""
    settings = json.dumps([config.to_dict(), scenario_ref, assumed_accuracy], sort_keys=True, default=str)
    digest = hashlib.sha256(settings.encode()).hexdigest()[:8]
    return Path("logs") / f"sim-seed{seed}-{digest}.mcap"


def run_sim(args: argparse.Namespace, usage_error: type[Exception]) -> tuple[dict, int]:
    """Run the trial; (summary, exit code). Bad input raises ``usage_error`` with what to do."""
    scenario_ref = args.scenario or "default"
    try:
        scenario = load_scenario(scenario_ref)
    except (ConfigError, OSError, ValueError) as exc:
        raise usage_error(f"harps sim: {exc}") from None
    if args.assumed_accuracy is not None:
        scenario = dataclasses.replace(scenario, human=dataclasses.replace(scenario.human, assumed_accuracy=args.assumed_accuracy))
    try:
        config = session_config(args)
    except ValueError as exc:
        raise usage_error(f"harps sim: {exc}") from None
    path = Path(args.out) if args.out else default_log_path(config, scenario_ref, args.seed, args.assumed_accuracy)
    if path.suffix != ".mcap":
        raise usage_error(f"harps sim: --out {path}: the log file name must end in .mcap")
    err = Console(stderr=True)
    err.print("compiling kernels (cached after the first run)...", style="dim")
    session = Session(scenario, config, seed=args.seed)
    metadata = {
        "scenario": scenario_ref, "scenario_name": scenario.name, "seed": str(args.seed), "mode": config.mode,
        "human": config.human, "planner": config.planner,
        "config": {**config.to_dict(), "assumed_accuracy": scenario.human.assumed_accuracy,
                   "assumed_availability": scenario.human.assumed_availability},
        "versions": versions(),
    }
    start_ns = time.time_ns()
    previous = {s: signal.signal(s, _raise_stopped) for s in (signal.SIGTERM, signal.SIGHUP)}
    code = 0
    try:
        with Recorder(path, metadata, start_ns, roads=(scenario.node_array, scenario.edge_array)) as rec:
            try:
                with Progress(TextColumn("harps sim"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f} simulated s"),
                              console=err, transient=True) as progress:
                    task = progress.add_task("trial", total=float(scenario.drone.flight_time_s))
                    while not session.finished:
                        for event in session.step():
                            rec.write(event)
                        progress.update(task, completed=session.time)
            except _Stopped as stop:
                for event in session.stop():
                    rec.write(event)
                err.print(f"harps sim: {stop} received: trial stopped, log finished")
                code = 128 + stop.signum
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    summary = {**session.summary(), "file": str(path)}
    return summary, code
