"""``harps sim``: one headless trial with a simulated human (or none), logged to MCAP.

The trial runs as fast as the CPU allows; a progress bar on stderr shows the simulated time.
With ``--json`` stdout is the trial's summary alone, as one JSON line; it is the same for the same seed
and settings, file name included (the default name is derived from them, not from the clock).
SIGTERM and SIGHUP end the trial as "stopped" and finish the log before exiting.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn

from harps.core.errors import HarpsError, SettingError
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, run_trial
from harps.output import prepare_output_file
from harps.stop_signals import stop_on_signals


def _refuse_unused(given: dict[str, bool], why: str) -> None:
    """A SettingError naming the options of ``given`` that were given, if any: ``why`` they do nothing."""
    if unused := [flag for flag, was_given in given.items() if was_given]:
        raise SettingError(f"{why}: leave out {', '.join(unused)}")


def session_config(args: argparse.Namespace) -> SessionConfig:
    """The session settings the command line asks for (defaults from :class:`SessionConfig`).

    Options that the trial would not use are refused rather than recorded: a baseline policy does
    not plan, and with ``--human none`` there is no operator to configure."""
    base = SessionConfig()
    if args.policy != "pomcp":
        planning = {
            "--planner": args.planner != base.planner,
            "--tie-break": args.tie_break != base.tie_break,
            "--sims": args.sims is not None,
            "--no-close-search": args.no_close_search,
        }
        _refuse_unused(planning, f"--policy {args.policy} decides without the planner")
    if args.human == "none":
        operator = {
            "--mode": args.mode != base.mode,
            "--accuracy": args.accuracy is not None,
            "--availability": args.availability is not None,
            "--sketch-interval": args.sketch_interval is not None,
            "--assumed-accuracy": args.assumed_accuracy is not None,
        }
        _refuse_unused(operator, "--human none has no operator to set")
    human_model = base.human_model
    changes = {}
    if args.accuracy is not None:
        changes["accuracy"] = args.accuracy
    if args.availability is not None:
        changes["availability"] = args.availability
    if args.sketch_interval is not None:
        changes["sketch_interval_s"] = args.sketch_interval
    human_model = dataclasses.replace(human_model, **changes)
    config = SessionConfig(
        mode=args.mode,
        human=args.human,
        planner=args.planner,
        policy=args.policy,
        human_model=human_model,
        close_search=None if args.no_close_search else base.close_search,
        tie_break=args.tie_break,
    )
    return config.with_budget(simulations=args.sims, particles=args.particles)


def default_log_path(spec: TrialSpec) -> Path:
    """``logs/sim-seed<N>-<hash of the settings>.mcap``: the same trial always gets the same name."""
    settings = json.dumps(spec.to_dict(), sort_keys=True, default=str)
    digest = hashlib.sha256(settings.encode()).hexdigest()[:8]
    return Path("logs") / f"sim-seed{spec.seed}-{digest}.mcap"


def run_sim(args: argparse.Namespace, usage_error: type[Exception]) -> tuple[dict, int]:
    """Run the trial; (summary, exit code). Bad input raises ``usage_error`` with what to do."""
    try:
        config = session_config(args)
    except HarpsError as exc:
        raise usage_error(f"harps sim: {exc}") from None
    spec = TrialSpec(
        seed=args.seed, session=config, scenario=args.scenario or "default", assumed_accuracy=args.assumed_accuracy
    )
    try:
        scenario = spec.load()
    except (HarpsError, OSError) as exc:
        raise usage_error(f"harps sim: {exc}") from None
    path = Path(args.out) if args.out else default_log_path(spec)
    if path.suffix != ".mcap":
        raise usage_error(f"harps sim: --out {path}: the log file name must end in .mcap")
    prepare_output_file(path)
    err = Console(stderr=True)
    err.print("compiling kernels (cached after the first run)...", style="dim")
    progress = Progress(
        TextColumn("harps sim"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} simulated s"),
        console=err,
        transient=True,
    )
    with stop_on_signals() as request, progress:
        task = progress.add_task("trial", total=float(scenario.drone.flight_time_s))
        summary = run_trial(spec, path, on_second=lambda t: progress.update(task, completed=t), stop=request.event)
    for timing in ("wall_s", "planning_s"):  # the same summary for the same trial: no wall-clock figures in it
        summary.pop(timing)
    if request.signum is not None:
        err.print(request.report("harps sim", summary["reason"]))
        return summary, request.exit_code()
    return summary, 0
