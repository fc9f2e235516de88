"""The ``harps`` command line: the subcommands, their options and their exit codes.

Exit codes: 0 success, 2 bad input (a message on stderr says what was wrong and what to do),
1 a failure of the run itself. With ``--json`` stdout is one JSON object on one line, and the
tables go to stderr.
"""

from __future__ import annotations

import argparse
import errno
import importlib.metadata
import math
import sys
from collections.abc import Callable, Sequence

from rich.console import Console
from rich.table import Table
from rich.text import Text

from harps.arguments import (
    EXIT_FAILURE,
    EXIT_OK,
    EXIT_USAGE,
    OneLineParser,
    non_negative_int,
    particles,
    positive_float,
    positive_int,
    probability,
    simulations,
    typed,
)
from harps.commands import MAX_SPEED
from harps.core.domain.scenario import ASSUMED_HIGH, ASSUMED_LOW
from harps.core.errors import HarpsError
from harps.core.printable import visible
from harps.output import print_json, report_console


class UsageError(HarpsError):
    """A mistake in the command line: reported in one line with exit code 2."""


_assumed_probability = typed(
    float, lambda v: ASSUMED_LOW <= v <= ASSUMED_HIGH, f"a number between {ASSUMED_LOW:g} and {ASSUMED_HIGH:g}"
)
_clock_speed = typed(
    float, lambda v: math.isfinite(v) and 0 < v <= MAX_SPEED, f"a speed above 0 and at most {MAX_SPEED:g}"
)


def _version() -> str:
    try:
        return importlib.metadata.version("harps")
    except importlib.metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand of the contract; the defaults shown are the configurations' own."""
    from harps.core.domain.predictive import LIVE_PLANNER, PLANNERS, TIE_BREAKS
    from harps.core.mission.modes import MODES
    from harps.core.mission.policies import POLICIES
    from harps.core.mission.session import SessionConfig
    from harps.core.sim.human import SimulatedHumanConfig
    from harps.core.studies.bench import PROBLEMS, BenchSettings
    from harps.core.studies.catalogue import EVALUATION_FIRST_SEED, TUNING_SEEDS

    modes = tuple(reversed(MODES))  # both first: the default
    mission, human, bench_defaults = SessionConfig(), SimulatedHumanConfig(), BenchSettings()
    sims_help = f"simulations per decision (default {mission.simulations})"
    particles_help = f"belief particles (default {mission.particles})"
    tie_break_help = (
        f"how a search chooses among moves its returns cannot tell apart (default {mission.tie_break}):"
        " sighting, the flight that would see the belief's target most; centroid, the move ending nearest"
        " the belief's mean; none, the highest mean return"
    )
    parser = OneLineParser(prog="harps", description="Human-assisted robotic search: planner, console, studies.")
    parser.add_argument("--version", action="version", version=f"harps {_version()}")
    sub = parser.add_subparsers(dest="command", parser_class=OneLineParser, metavar="COMMAND")
    parser.subcommands = sub.choices

    tui = sub.add_parser("tui", help="the operator console (default)")
    tui.add_argument("--scenario", metavar="PATH", help="scenario TOML file (default: the embedded scenario)")
    tui.add_argument("--seed", type=non_negative_int, default=None, help="random seed")
    tui.add_argument("--mode", choices=modes, default="both", help="what the operator may do")
    tui.add_argument(
        "--speed",
        type=_clock_speed,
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
        f" at least {mission.simulations})",
    )
    tui.add_argument("--particles", type=particles, default=None, help=particles_help)

    replay = sub.add_parser("replay", help="play back a logged session")
    replay.add_argument("session", metavar="SESSION.mcap")
    replay.add_argument("--speed", type=_clock_speed, default=1.0, help="playback speed (default 1)")
    replay.add_argument("--scenario", metavar="PATH", help="the scenario, when the log's own cannot be found")

    script = sub.add_parser("script", help="a keyboard-driven trial from a script, headless")
    script.add_argument("script", metavar="SCRIPT", help="the script file (format: harps_tui/script.py, examples/)")
    script.add_argument("--out", metavar="FILE.mcap", help="log file (default logs/script-<name>-seed<N>.mcap)")
    script.add_argument(
        "--seed", type=non_negative_int, default=None, help="session seed (default: the script's, else 0)"
    )
    script.add_argument("--json", action="store_true", help="print the summary as one JSON line")

    sim = sub.add_parser("sim", help="one headless trial with a simulated human")
    sim.add_argument("--seed", type=non_negative_int, default=0, help="session seed (default 0)")
    sim.add_argument(
        "--human", choices=("sim", "none"), default="sim", help="simulated operator, or none (default sim)"
    )
    sim.add_argument("--mode", choices=modes, default="both", help="what the human may do (default both)")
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
        type=_assumed_probability,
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
    sim.add_argument("--tie-break", choices=TIE_BREAKS, default=mission.tie_break, help=tie_break_help)
    sim.add_argument("--sims", type=simulations, default=None, help=sims_help)
    sim.add_argument("--particles", type=particles, default=None, help=particles_help)
    sim.add_argument("--scenario", metavar="PATH", help="scenario TOML file or embedded name (default: default)")
    sim.add_argument("--out", metavar="FILE.mcap", help="log file (default logs/sim-seed<N>-<settings hash>.mcap)")
    sim.add_argument("--json", action="store_true", help="print the summary as one JSON line")

    study = sub.add_parser("study", help="a batch study over many trials")
    study.add_argument(
        "name", metavar="NAME", help="human, predictive, accuracy, availability, sketch-rate, modes, sketch-count"
    )
    study.add_argument("--trials", type=positive_int, default=None, help="trials per arm (default: the study's)")
    study.add_argument("--workers", type=positive_int, default=None, help="local processes (default: one per core)")
    study.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    study.add_argument("--out", metavar="DIR", help="results folder (default logs/studies)")
    study.add_argument("--sims", type=simulations, default=None, help=sims_help)
    study.add_argument("--particles", type=particles, default=None, help=particles_help)
    study.add_argument(
        "--no-close-search",
        action="store_true",
        help="every arm searches a concentrated belief like any other (one-action tree throughout)",
    )
    study.add_argument("--tie-break", choices=TIE_BREAKS, default=mission.tie_break, help=tie_break_help)
    study.add_argument(
        "--seed",
        type=positive_int,
        default=EVALUATION_FIRST_SEED,
        help=f"seed of each arm's first trial (default {EVALUATION_FIRST_SEED}: the held-out seeds; "
        f"settings were tuned on {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1})",
    )
    study.add_argument("--json", action="store_true", help="print the figures as one JSON line")

    analyze = sub.add_parser("analyze", help="metrics and plots from session logs")
    analyze.add_argument("paths", nargs="+", metavar="FILE_OR_DIR")
    analyze.add_argument("--out", metavar="DIR", help="folder for the table and the plots (default: none written)")
    analyze.add_argument("--json", action="store_true", help="print the figures as one JSON line")

    bench = sub.add_parser("bench", help="planner and filter benchmark on whole episodes")
    bench.add_argument("--problem", choices=PROBLEMS, default="harps", help="problem (default harps)")
    bench.add_argument(
        "--sims",
        type=simulations,
        default=bench_defaults.simulations,
        help=f"simulations per decision (default {bench_defaults.simulations})",
    )
    bench.add_argument(
        "--episodes",
        type=positive_int,
        default=bench_defaults.episodes,
        help=f"episodes to play (default {bench_defaults.episodes})",
    )
    bench.add_argument(
        "--particles",
        type=particles,
        default=bench_defaults.particles,
        help=f"belief particles (default {bench_defaults.particles})",
    )
    bench.add_argument(
        "--seed",
        type=non_negative_int,
        default=bench_defaults.seed,
        help=f"episode e uses seed + e (default {bench_defaults.seed})",
    )
    bench.add_argument("--exploration", type=positive_float, default=None, help="UCB1 constant (default per problem)")
    bench.add_argument("--backup", choices=("mean", "max"), default=None, help="value backup (default per problem)")
    bench.add_argument(
        "--planner",
        choices=PLANNERS,
        default=bench_defaults.planner,
        help=f"HARPS: plan per likely observation, or once per decision (default {bench_defaults.planner})",
    )
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    return parser


def run_bench_command(args: argparse.Namespace) -> int:
    """``harps bench``: play episodes, print the figures."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from harps.core.studies.bench import BenchSettings, run_bench

    settings = BenchSettings(
        problem=args.problem,
        simulations=args.sims,
        episodes=args.episodes,
        particles=args.particles,
        seed=args.seed,
        exploration=args.exploration,
        backup=args.backup,
        planner=args.planner,
    )
    err = Console(stderr=True)
    with Progress(
        TextColumn(f"bench {args.problem}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} episodes"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    ) as progress:
        err.print("compiling kernels (cached after the first run)...", style="dim")
        task = progress.add_task("episodes", total=settings.episodes)
        result = run_bench(settings, progress=lambda done, total: progress.update(task, completed=done))
    out = report_console(args.json)
    table = Table(title=f"harps bench --problem {args.problem}", show_header=False)
    sem = "n/a" if result.return_sem is None else f"{result.return_sem:.2f}"
    rows = [
        ("episodes", f"{result.episodes} ({result.decisions} decisions)"),
        ("simulations per decision", f"{settings.simulations}"),
        ("particles", f"{settings.particles}"),
        ("sims/s", f"{result.sims_per_s:,.0f}"),
        ("model steps/s", f"{result.steps_per_s:,.0f}"),
        ("median planning step", f"{result.decision_ms_median:.2f} ms"),
        ("mean belief update", f"{result.update_ms_mean:.3f} ms"),
        ("mean discounted return", f"{result.return_mean:.2f} ± {sem} (s.e.)"),
        ("JIT warm-up", f"{result.warmup_s:.2f} s"),
    ]
    for key, value in rows:
        table.add_row(key, value)
    out.print(table)
    if args.json:
        print_json(result.to_json())
    return EXIT_OK


def run_sim_command(args: argparse.Namespace) -> int:
    """``harps sim``: one headless trial; a table of its figures and, with --json, the summary."""
    from harps.sim import run_sim

    summary, code = run_sim(args, UsageError)
    _print_summary(f"harps sim --seed {args.seed}", summary, args.json)
    return code


def run_script_command(args: argparse.Namespace) -> int:
    """``harps script``: a scripted console trial, headless; the same figures as ``harps sim``."""
    from harps.script import run_script

    summary, code = run_script(args, UsageError)
    _print_summary(f"harps script {args.script}", summary, args.json)
    return code


def _print_summary(title: str, summary: dict, as_json: bool) -> None:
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


def run_study_command(args: argparse.Namespace) -> int:
    """``harps study NAME``: run or resume a batch study and report it."""
    from harps.study import run_study

    return run_study(args, UsageError)


def run_tui_command(args: argparse.Namespace) -> int:
    """``harps`` / ``harps tui``: the operator console."""
    from harps.tui import run_tui

    return run_tui(args, UsageError)


def run_replay_command(args: argparse.Namespace) -> int:
    """``harps replay``: play back a session log."""
    from harps.replay import run_replay

    return run_replay(args, UsageError)


def run_analyze_command(args: argparse.Namespace) -> int:
    """``harps analyze``: metrics and plots from session logs."""
    from harps.analyze import run_analyze

    return run_analyze(args)


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "tui": run_tui_command,
    "script": run_script_command,
    "replay": run_replay_command,
    "bench": run_bench_command,
    "sim": run_sim_command,
    "study": run_study_command,
    "analyze": run_analyze_command,
}


_OS_PROBLEMS = {
    errno.ENOSPC: "the disk is full; free some space (what was written so far stays readable)",
    errno.EDQUOT: "the disk quota is used up; free some space (what was written so far stays readable)",
    errno.EACCES: "permission denied: choose a folder you can write to",
    errno.EPERM: "permission denied: choose a folder you can write to",
    errno.EROFS: "the file system is read-only: choose a writable folder",
    errno.EISDIR: "is a folder: give a file name",
    errno.ENOTDIR: "part of the path is a file, not a folder: choose another path",
    errno.EEXIST: "a file is in the way of a folder the output needs: choose another path",
    errno.ENOENT: "no such file or folder",
    errno.ENAMETOOLONG: "the name is too long: choose a shorter path",
}


def os_problem(exc: OSError) -> str:
    """What an operating-system refusal means for the user, and what to do."""
    return _OS_PROBLEMS.get(exc.errno or 0, exc.strerror or str(exc))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``harps`` and ``python -m harps``."""
    parser = build_parser()
    words = list(sys.argv[1:] if argv is None else argv)
    if not words or (words[0].startswith("-") and words[0] not in ("-h", "--help", "--version")):
        # plain ``harps [options]`` is the console; an option neither knows is the top level's to
        # name (``harps --verison``), as the user typed no command
        args, extra = parser.parse_known_args(["tui", *words])
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
    else:
        args = parser.parse_args(words)
    command = args.command
    handler = COMMANDS[command]
    try:
        return handler(args)
    except UsageError as exc:  # messages quote paths and names given: shown, never obeyed by the terminal
        sys.stderr.write(f"{visible(str(exc), lines=True)}\n")
        return EXIT_USAGE
    except HarpsError as exc:  # a refusal a subcommand did not word itself: still the user's input
        sys.stderr.write(f"harps {command}: {visible(str(exc), lines=True)}\n")
        return EXIT_USAGE
    except OSError as exc:  # an output the system refused: a full disk, a read-only folder, a path in the way
        given = getattr(args, "out", None) or getattr(args, "log_dir", None)
        where = str(given or exc.filename or "the output")
        detail = os_problem(exc)
        if exc.filename and str(exc.filename) != where:  # a folder on the way was refused: name it too
            detail = f"{exc.filename}: {detail}"
        sys.stderr.write(f"harps {command}: {visible(where)}: {visible(detail)}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"harps {command}: interrupted\n")
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
