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
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table
from rich.text import Text

from harps.cli.arguments import UsageError, non_negative_int, particles, positive_float, probability, simulations
from harps.cli.options import assumed_probability, modes, particles_help, sims_help, tie_break_help
from harps.cli.output import prepare_output_file, print_json, report_console
from harps.cli.stop_signals import stop_on_signals
from harps.core.errors import HarpsError, SettingError
from harps.core.printable import visible

if TYPE_CHECKING:
    from harps.core.mission.session import SessionConfig
    from harps.core.mission.trial import TrialSpec

NAME = "sim"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps sim`` and its options."""
    from harps.core.mission.policies import POLICIES
    from harps.core.mission.session import SessionConfig
    from harps.core.planning.decision_maker import PLANNERS, TIE_BREAKS
    from harps.core.sim.human import SimulatedHumanConfig

    mission, human = SessionConfig(), SimulatedHumanConfig()
    sim = sub.add_parser(NAME, help="one headless trial with a simulated human")
    sim.add_argument("--seed", type=non_negative_int, default=0, help="session seed (default 0)")
    sim.add_argument(
        "--human", choices=("sim", "none"), default="sim", help="simulated operator, or none (default sim)"
    )
    sim.add_argument("--mode", choices=modes(), default="both", help="what the human may do (default both)")
    sim.add_argument(
        "--accuracy",
        type=probability,
        default=None,
        help=f"the simulated human's true accuracy (default {human.accuracy:g})",
    )
    sim.add_argument(
        "--availability",
        type=probability,
        default=None,
        help=f"its true availability (default {human.availability:g})",
    )
    sim.add_argument(
        "--assumed-accuracy",
        type=assumed_probability,
        default=None,
        help="the accuracy the robot assumes (default: the scenario's)",
    )
    sim.add_argument(
        "--sketch-interval",
        type=positive_float,
        default=None,
        help=f"mean seconds between sketches (default {human.sketch_interval_s:g})",
    )
    sim.add_argument(
        "--planner",
        choices=PLANNERS,
        default=mission.planner,
        help=f"default {mission.planner}: plan once the action has ended, with the whole budget",
    )
    sim.add_argument(
        "--policy",
        choices=POLICIES,
        default="pomcp",
        help="who decides: the planner (pomcp, the default) or a baseline",
    )
    sim.add_argument(
        "--no-close-search",
        action="store_true",
        help="search a concentrated belief like any other (by default: a tree 3 actions deep, 3x the budget)",
    )
    sim.add_argument("--tie-break", choices=TIE_BREAKS, default=mission.tie_break, help=tie_break_help())
    sim.add_argument("--sims", type=simulations, default=None, help=sims_help())
    sim.add_argument("--particles", type=particles, default=None, help=particles_help())
    sim.add_argument("--scenario", metavar="PATH", help="scenario TOML file or embedded name (default: default)")
    sim.add_argument("--out", metavar="FILE.mcap", help="log file (default logs/sim-seed<N>-<settings hash>.mcap)")
    sim.add_argument("--json", action="store_true", help="print the summary as one JSON line")


def _refuse_unused(given: dict[str, bool], why: str) -> None:
    """A SettingError naming the options of ``given`` that were given, if any: ``why`` they do nothing."""
    if unused := [flag for flag, was_given in given.items() if was_given]:
        raise SettingError(f"{why}: leave out {', '.join(unused)}")


def session_config(args: argparse.Namespace) -> SessionConfig:
    """The session settings the command line asks for (defaults from :class:`SessionConfig`).

    Options that the trial would not use are refused rather than recorded: a baseline policy does
    not plan, and with ``--human none`` there is no operator to configure."""
    from harps.core.mission.session import SessionConfig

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


def run(args: argparse.Namespace) -> int:
    """Run the trial; print a table of its figures and, with ``--json``, the summary; the exit code."""
    summary, code = run_sim(args)
    print_summary(f"harps sim --seed {args.seed}", summary, args.json)
    return code


def run_sim(args: argparse.Namespace) -> tuple[dict[str, Any], int]:
    """Run the trial; (summary, exit code). Bad input raises :class:`UsageError` with what to do."""
    from harps.core.mission.trial import TrialSpec, run_trial

    try:
        config = session_config(args)
    except HarpsError as exc:
        raise UsageError(f"harps sim: {exc}") from None
    spec = TrialSpec(
        seed=args.seed, session=config, scenario=args.scenario or "default", assumed_accuracy=args.assumed_accuracy
    )
    try:
        scenario = spec.load()
    except (HarpsError, OSError) as exc:
        raise UsageError(f"harps sim: {exc}") from None
    path = Path(args.out) if args.out else default_log_path(spec)
    if path.suffix != ".mcap":
        raise UsageError(f"harps sim: --out {path}: the log file name must end in .mcap")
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
        trial = run_trial(
            spec, path, scenario=scenario, on_second=lambda t: progress.update(task, completed=t), stop=request.event
        )
    summary = trial.to_json(timings=False)  # the same summary for the same trial: no wall-clock figures in it
    if request.signum is not None:
        err.print(request.report("harps sim", summary["reason"]))
        return summary, request.exit_code()
    return summary, 0


def print_summary(title: str, summary: dict[str, Any], as_json: bool) -> None:
    """A trial's figures as a table (stderr with ``as_json``), then the summary as one JSON line."""
    # The log's path and the names are data: Text cells, so "[/]" in a path is neither markup nor an error.
    table = Table(title=Text(visible(title)), show_header=False)
    ttc = summary["time_to_capture_s"]
    seen = summary["first_sighting_s"]
    rows = [
        ("result", f"captured at {ttc:.1f} s" if summary["captured"] else f"not captured ({summary['reason']})"),
        (
            "mode / human / planner",
            f"{summary['mode']} / {summary['human']} / "
            + (summary["planner"] if summary.get("policy", "pomcp") == "pomcp" else f"{summary['policy']} (baseline)"),
        ),
        ("target first seen", "never" if seen is None else f"at {seen:.1f} s"),
        ("decisions", str(summary["decisions"])),
        ("questions / answers", f"{summary['questions']} / {summary['answers']}"),
        ("statements / sketches", f"{summary['statements']} / {summary['sketches']}"),
        ("log", summary["file"]),
    ]
    for key, value in rows:
        table.add_row(key, Text(visible(value)))
    report_console(as_json).print(table)
    if as_json:
        print_json(summary)
