"""``harps bench``: whole episodes of a problem, planned and filtered, and the speed and returns they show."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

from harps.cli.arguments import EXIT_OK, non_negative_int, particles, positive_float, positive_int, simulations
from harps.cli.output import print_json, report_console

NAME = "bench"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps bench`` and its options."""
    from harps.core.planning.decision_maker import PLANNERS
    from harps.core.studies.bench import PROBLEMS, BenchSettings

    defaults = BenchSettings()
    bench = sub.add_parser(NAME, help="planner and filter benchmark on whole episodes")
    bench.add_argument("--problem", choices=PROBLEMS, default="harps", help="problem (default harps)")
    bench.add_argument(
        "--sims",
        type=simulations,
        default=defaults.simulations,
        help=f"simulations per decision (default {defaults.simulations})",
    )
    bench.add_argument(
        "--episodes",
        type=positive_int,
        default=defaults.episodes,
        help=f"episodes to play (default {defaults.episodes})",
    )
    bench.add_argument(
        "--particles",
        type=particles,
        default=defaults.particles,
        help=f"belief particles (default {defaults.particles})",
    )
    bench.add_argument(
        "--seed",
        type=non_negative_int,
        default=defaults.seed,
        help=f"episode e uses seed + e (default {defaults.seed})",
    )
    bench.add_argument("--exploration", type=positive_float, default=None, help="UCB1 constant (default per problem)")
    bench.add_argument("--backup", choices=("mean", "max"), default=None, help="value backup (default per problem)")
    bench.add_argument(
        "--planner",
        choices=PLANNERS,
        default=defaults.planner,
        help=f"HARPS: plan per likely observation, or once per decision (default {defaults.planner})",
    )
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON line")


def run(args: argparse.Namespace) -> int:
    """Play the episodes, print the figures."""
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
