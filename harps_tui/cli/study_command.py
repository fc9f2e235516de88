"""``harps study NAME``: a batch study of headless trials, its statistics and its report.

Trials go to ``OUT/NAME/<arm>/seed<k>.mcap`` with a JSON result beside each; re-running the same
command skips every finished trial (resume). A progress bar on stderr shows trials done and the
time left. At the end ``OUT/NAME`` holds ``trials.csv``, ``arms.csv``, the plots and ``report.md``.
With ``--scheduler tcp://host:port`` the trials run on a Dask cluster (its workers must see
``OUT``: a shared file system). One run at a time per study folder: a second ``harps study`` on
the same ``OUT/NAME`` is refused while the first is running.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from harps.cli.arguments import UsageError, particles, positive_int, simulations
from harps.cli.options import particles_help, sims_help, tie_break_help
from harps.cli.output import print_json, report_console
from harps.core.mission.session import SessionConfig
from harps.core.printable import visible
from harps.core.studies.catalogue import (
    EVALUATION_FIRST_SEED,
    STUDIES,
    TUNING_SEEDS,
    Study,
    StudySettings,
    make_study,
)
from harps.core.studies.runner import (
    SchedulerAddressError,
    StudyBusyError,
    StudySettingsError,
    check_scheduler,
    claim_settings,
    read_result,
    run_tasks,
    study_lock,
    study_tasks,
)

DEFAULT_OUT = Path("logs") / "studies"
NAME = "study"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps study`` and its options."""
    from harps.core.planning.decision_maker import TIE_BREAKS

    study = sub.add_parser(NAME, help="a batch study over many trials")
    study.add_argument("name", metavar="NAME", help=", ".join(STUDIES))
    study.add_argument("--trials", type=positive_int, default=None, help="trials per arm (default: the study's)")
    study.add_argument("--workers", type=positive_int, default=None, help="local processes (default: one per core)")
    study.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    study.add_argument("--out", metavar="DIR", help="results folder (default logs/studies)")
    study.add_argument("--sims", type=simulations, default=None, help=sims_help())
    study.add_argument("--particles", type=particles, default=None, help=particles_help())
    study.add_argument(
        "--no-close-search",
        action="store_true",
        help="every arm searches a concentrated belief like any other (one-action tree throughout)",
    )
    study.add_argument("--tie-break", choices=TIE_BREAKS, default=SessionConfig.tie_break, help=tie_break_help())
    study.add_argument(
        "--seed",
        type=positive_int,
        default=EVALUATION_FIRST_SEED,
        help=f"seed of each arm's first trial (default {EVALUATION_FIRST_SEED}: the held-out seeds; "
        f"settings were tuned on {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1})",
    )
    study.add_argument("--json", action="store_true", help="print the figures as one JSON line")


def _command_line(args: argparse.Namespace) -> str:
    parts = ["harps study", args.name]
    for flag, value in (
        ("--trials", args.trials),
        ("--sims", args.sims),
        ("--particles", args.particles),
        ("--seed", args.seed if args.seed != EVALUATION_FIRST_SEED else None),
    ):
        if value is not None:
            parts.append(f"{flag} {value}")
    if args.no_close_search:
        parts.append("--no-close-search")
    if args.tie_break != SessionConfig.tie_break:
        parts.append(f"--tie-break {args.tie_break}")
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the study; print its figures; 0, or 1 when trials failed.

    The study folder stays locked from the first look at its results to the report, so another
    run can neither add trials under this one's count nor rewrite the report halfway.
    """
    if args.name not in STUDIES:
        raise UsageError(f"harps study: no study called {args.name!r}; studies: {', '.join(STUDIES)}")
    if args.scheduler is not None:
        try:
            check_scheduler(args.scheduler)
        except SchedulerAddressError as exc:
            raise UsageError(f"harps study: --scheduler {exc}") from None
    settings = StudySettings(
        simulations=args.sims,
        particles=args.particles,
        close_search=not args.no_close_search,
        tie_break=args.tie_break,
    )
    study = make_study(args.name, settings)
    trials = args.trials or study.default_trials
    out = Path(args.out) if args.out else DEFAULT_OUT
    where = out / study.name
    try:
        with study_lock(where):
            warning = claim_settings(where, settings)
            if warning is not None:
                Console(stderr=True).print(Text(visible(f"harps study: {warning}"), style="yellow"))
            return _run_locked(args, study, trials, where)
    except StudyBusyError as exc:
        raise UsageError(
            f"harps study: {exc.holder} is running in {exc.folder}; wait for it to finish or choose another --out"
        ) from None
    except StudySettingsError as exc:
        raise UsageError(f"harps study: {exc}") from None


def _run_locked(args: argparse.Namespace, study: Study, trials: int, where: Path) -> int:
    tasks = study_tasks(study, trials, where, first_seed=args.seed)
    finished = sum(read_result(t) is not None for t in tasks)
    err = Console(stderr=True)
    err.print(
        Text(
            visible(
                f"harps study {study.name}: {len(study.arms)} arms x {trials} trials = {len(tasks)} "
                f"({finished} already done) into {where}"
            ),
            style="dim",
        )
    )
    t0 = time.perf_counter()
    with Progress(
        TextColumn(f"study {study.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=err,
        transient=False,
    ) as progress:
        bar = progress.add_task("trials", total=len(tasks), completed=finished)
        results, failures = run_tasks(
            tasks, workers=args.workers, scheduler=args.scheduler, on_done=lambda _task, _result: progress.advance(bar)
        )
    elapsed = time.perf_counter() - t0
    ran = len(tasks) - finished - len(failures)
    from harps.analysis.study_report import write_report  # pandas and plots: only for the report

    report = write_report(study, results, where, _command_line(args))
    report.update(
        {
            "trials_per_arm": trials,
            "ran": ran,
            "resumed": finished,
            "failed": len(failures),
            "elapsed_s": elapsed,
            "trials_per_hour": ran / elapsed * 3600 if ran and elapsed > 0 else None,
            "out": str(where),
        }
    )
    table = Table(title=f"harps study {study.name} ({trials} trials per arm)")
    for column in ("arm", "trials", "captured", "rate", "95% interval", "mean TTC", "seen", "lost after", "paper"):
        table.add_column(column, justify="left" if column == "arm" else "right")
    for arm in report["arms"]:
        rate = arm["capture_rate"]
        table.add_row(
            arm["arm"],
            str(arm["trials"]),
            str(arm["captured"]),
            "-" if rate is None else f"{rate:.2f}",
            "-" if arm["ci_low"] is None else f"{arm['ci_low']:.2f}-{arm['ci_high']:.2f}",
            "-" if arm["ttc_mean_s"] is None else f"{arm['ttc_mean_s']:.0f} s",
            "-" if arm["sighted"] is None else str(arm["sighted"]),
            "-" if arm["lost_after_sighting"] is None else str(arm["lost_after_sighting"]),
            "-" if arm["paper_rate"] is None else f"{arm['paper_rate']:.2f}",
        )
    out_console = report_console(args.json)
    out_console.print(table)
    for c in report["comparisons"]:
        out_console.print(
            f"{c['arm']} vs {c['control']}: {c['rate']:.2f} vs {c['control_rate']:.2f}, "
            f"McNemar p = {c['p']:.2g} ({c['arm_only']} vs {c['control_only']} discordant), "
            + (
                f"binomial p = {c['p_binomial']:.2g}"
                if c["p_binomial"] is not None
                else "no binomial test (the control's rate is 0 or 1)"
            ),
            markup=False,
        )
    if report["baselines"]:
        b = report["baselines"]
        gap, (lo, hi) = b["gap_closure"], b["gap_closure_ci"]
        rates = f"random ({b['rates']['random']:.2f}) to clairvoyant ({b['rates']['clairvoyant']:.2f})"
        closes = (
            f"random and clairvoyant captured at the same rate: no gap to close ({b['trials']} seeds)"
            if gap is None
            else f"{b['alone']} closes {gap:.2f} (95% CI {lo:.2f}-{hi:.2f}) of the gap from {rates}"
            f" over {b['trials']} seeds"
        )
        out_console.print(
            closes + (f"; arms above the bound: {', '.join(b['above_bound'])}" if b["above_bound"] else ""),
            markup=False,
        )
    if report["trend"]:
        tr = report["trend"]
        out_console.print(f"trend over {tr['over']}: z = {tr['z']:.2f}, p = {tr['p']:.2g}")
    if report["sims_per_s"]:
        out_console.print(f"planner: {report['sims_per_s']:,.0f} simulations/s over every search of the study")
    rate = f", {report['trials_per_hour']:.0f} trials/hour" if report["trials_per_hour"] else ""
    out_console.print(
        Text(visible(f"{ran} trials run in {elapsed:.0f} s{rate}; {finished} resumed; report: {report['report']}"))
    )
    for failure in failures:  # the error is a traceback: brackets and quoted values in it are text
        err.print(
            Text(
                visible(
                    f"harps study: trial {failure.task.arm} seed {failure.task.spec.seed} failed:\n{failure.error}",
                    lines=True,
                )
            )
        )
    if args.json:
        print_json(report)
    return 1 if failures else 0
