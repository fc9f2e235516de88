"""Captures of one policy or planner setting over a seed range, alone (no operator), seed by seed.

Run: ``python benchmarks/capture_runs.py --seeds 1-600 [--policy heuristic] [--no-close-search]
[--close-spread M] [--close-factor F] [--close-depth D] [--discount G] [--rollout random]
[--tie-break none|centroid] [--default-move heuristic --tie-break none] [--set default_z=2.5] [--particles N]
[--workers 2] [--out NAME.json]``; then
``python benchmarks/capture_runs.py --compare A.json B.json`` prints the paired comparison (the seeds
only A captured, only B, McNemar's exact p). This is how the settings in the README's "Decision
quality (HARPS)" were compared on the tuning seeds: trials play as a study's do, without logs, and
each result says whether the true target was ever seen (``first_sighting_s``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import sys
import time
import typing
from collections.abc import Callable
from typing import Any

from harps.analysis.statistics import mcnemar_exact
from harps.cli.arguments import (
    OneLineParser,
    output_file,
    particles,
    positive_float,
    positive_int,
    seed_range,
    seed_text,
)
from harps.core.domain.model import ROLLOUT_POLICIES
from harps.core.domain.scenario import Scenario, load_scenario
from harps.core.errors import SettingError
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import TIE_BREAKS, CloseSearch, harps_search
from harps.core.pomdp.pomcp import PlannerConfig


def session_config(setting: dict[str, Any]) -> SessionConfig:
    """The robot alone under ``setting`` (the JSON-ready form the results carry)."""
    config = SessionConfig(
        human="none",
        policy=setting["policy"],
        search=harps_search(**setting["set"]),
        default_move=setting["default_move"],
        tie_break=setting.get("tie_break", "none"),  # results from before the setting: none
        rollout=setting.get("rollout", SessionConfig.rollout),
        particles=int(setting.get("particles", SessionConfig.particles)),
    )
    if not setting["close_search"]:
        return dataclasses.replace(config, close_search=None)
    return dataclasses.replace(config, close_search=CloseSearch(**setting.get("close", {})))


def scenario_of(setting: dict[str, Any]) -> Scenario:
    """The default scenario, with ``setting``'s discount per second where it gives one (the robot
    plans with the scenario's discount; the world does not read it)."""
    scenario = load_scenario("default")
    if setting.get("discount") is None:
        return scenario
    reward = dataclasses.replace(scenario.reward, discount_per_s=float(setting["discount"]))
    return dataclasses.replace(scenario, reward=reward)


def play(job: tuple[int, dict[str, Any]]) -> dict[str, Any]:
    """One trial's summary."""
    seed, setting = job
    session = Session(scenario_of(setting), session_config(setting), seed=seed)
    session.run()
    return session.summary()


def outcomes(trials: list[dict[str, Any]]) -> tuple[int, int, int]:
    """(captured, the target never seen, seen and then lost) over result trials."""
    captured = sum(bool(t["captured"]) for t in trials)
    never = sum(t["first_sighting_s"] is None for t in trials)
    return captured, never, len(trials) - captured - never


def discordant(a: dict[int, bool], b: dict[int, bool], seeds: list[int]) -> tuple[int, int]:
    """(seeds only ``a`` captured, seeds only ``b`` captured): the pairs McNemar's test counts."""
    return sum(a[s] and not b[s] for s in seeds), sum(b[s] and not a[s] for s in seeds)


def results_file(path: str) -> dict[str, Any]:
    """An argparse type: a results file as :func:`write_results` writes it, checked for what its
    readers use (every trial's seed, capture and first sighting), else one line saying what is wrong."""
    try:
        with open(path) as f:
            results = json.load(f)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot read {path!r}: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise argparse.ArgumentTypeError(f"{path!r} is not JSON ({exc}): give a file --out wrote") from None
    trials = results.get("trials") if isinstance(results, dict) else None
    if not isinstance(trials, list) or not isinstance(results.get("setting", {}), dict):
        raise argparse.ArgumentTypeError(f"{path!r} has no list of trials: give a file --out wrote")
    for i, trial in enumerate(trials):
        ok = (
            isinstance(trial, dict)
            and isinstance(trial.get("seed"), int)
            and isinstance(trial.get("captured"), bool)
            and isinstance(trial.get("first_sighting_s", 0.0), (int, float, type(None)))
        )
        if not ok:
            raise argparse.ArgumentTypeError(
                f"{path!r}: trial {i} lacks a whole-number seed, a true/false captured or a first_sighting_s"
            )
    results["path"] = path
    return typing.cast(dict[str, Any], results)


def compare(first: dict[str, Any], second: dict[str, Any]) -> str:
    """The paired comparison of two result files over their common seeds, in one line; ValueError
    when they share no seed."""
    a, b = ({t["seed"]: bool(t["captured"]) for t in run["trials"]} for run in (first, second))
    seeds = sorted(set(a) & set(b))
    if not seeds:
        raise ValueError(f"{first['path']} and {second['path']} share no seed: compare runs of the same seeds")
    only_a, only_b = discordant(a, b, seeds)
    return (
        f"{len(seeds)} common seeds: {first['path']} captured {sum(a[s] for s in seeds)}, {second['path']}"
        f" {sum(b[s] for s in seeds)}; only the first {only_a}, only the second {only_b},"
        f" McNemar p = {mcnemar_exact(only_a, only_b):.2g}"
    )


def report_progress(trials: list[dict[str, Any]], total: int, seconds: float) -> None:
    """A line on stderr every twentieth of the run (and at its end): trials done, captured, the time so far."""
    done = len(trials)
    if done % max(1, total // 20) and done != total:
        return
    print(f"{done} of {total} trials, {outcomes(trials)[0]} captured ({seconds:.0f} s)", file=sys.stderr, flush=True)


def run_trials(play: Callable[[Any], dict[str, Any]], jobs: list[Any], workers: int) -> list[dict[str, Any]]:
    """``play`` of every job on ``workers`` processes, in the jobs' order, telling the progress."""
    started = time.perf_counter()
    trials: list[dict[str, Any]] = []
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for trial in pool.imap(play, jobs, chunksize=4):
            trials.append(trial)
            report_progress(trials, len(jobs), time.perf_counter() - started)
    return trials


def write_results(path: str, setting: dict[str, Any], seeds: str, trials: list[dict[str, Any]]) -> None:
    """The results file ``--compare`` reads: the setting, the seed range and every trial's summary."""
    with open(path, "w") as f:
        json.dump({"setting": setting, "seeds": seeds, "captured": outcomes(trials)[0], "trials": trials}, f)


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=seed_range, default=range(1, 201), help="first-last (default 1-200, tuning seeds)"
    )
    parser.add_argument("--policy", default="pomcp", choices=("pomcp", "random", "heuristic", "clairvoyant"))
    parser.add_argument("--no-close-search", action="store_true", help="SessionConfig.close_search = None")
    parser.add_argument("--close-spread", type=positive_float, help="CloseSearch.spread_m (default: the default's)")
    parser.add_argument(
        "--close-factor", type=positive_float, help="CloseSearch.budget_factor (default: the default's)"
    )
    parser.add_argument("--close-depth", type=positive_int, help="CloseSearch.tree_depth (default: the default's)")
    parser.add_argument(
        "--rollout", choices=tuple(ROLLOUT_POLICIES), default=SessionConfig.rollout, help="SessionConfig.rollout"
    )
    parser.add_argument("--discount", type=float, help="the scenario's reward.discount_per_s (default: its own)")
    parser.add_argument("--default-move", choices=("none", "heuristic"), default="none")
    parser.add_argument("--tie-break", choices=TIE_BREAKS, default=SessionConfig.tie_break)
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE", help="PlannerConfig fields")
    parser.add_argument(
        "--particles",
        type=particles,
        default=SessionConfig.particles,
        help="belief particles (SessionConfig.particles)",
    )
    parser.add_argument("--workers", type=positive_int, default=2)
    parser.add_argument("--out", type=output_file, help="write the results here (JSON)")
    parser.add_argument(
        "--compare", type=results_file, nargs=2, metavar="JSON", help="compare two result files instead"
    )
    args = parser.parse_args()
    if args.compare:
        try:
            print(compare(*args.compare))
        except ValueError as exc:
            parser.error(str(exc))
        return
    given = (("spread_m", args.close_spread), ("budget_factor", args.close_factor), ("tree_depth", args.close_depth))
    close = {key: value for key, value in given if value is not None}
    if args.no_close_search and close:
        parser.error(
            "--close-spread, --close-factor and --close-depth change the close search: leave them out with"
            " --no-close-search"
        )
    if args.discount is not None and not 0.0 < args.discount <= 1.0:
        parser.error(f"--discount must lie in (0, 1], got {args.discount}")
    seeds = args.seeds
    setting = {
        "policy": args.policy,
        "close_search": not args.no_close_search,
        "default_move": args.default_move,
        "tie_break": args.tie_break,
        "rollout": args.rollout,
        "close": close,
        "discount": args.discount,
        "set": parser.field_changes("--set", args.set, PlannerConfig),
        "particles": args.particles,
    }
    try:  # the workers build it again; a bad combination is told here, before any trial
        session_config(setting)
    except (SettingError, TypeError, ValueError) as exc:
        parser.error(str(exc))
    started = time.perf_counter()
    trials = run_trials(play, [(s, setting) for s in seeds], args.workers)
    captured, never, lost = outcomes(trials)
    seconds = time.perf_counter() - started
    print(
        f"seeds {seed_text(seeds)} ({setting}): {captured} of {len(trials)} captured; the target seen in"
        f" {len(trials) - never}, lost after it in {lost}, never seen in {never} ({seconds:.0f} s)"
    )
    if args.out:
        write_results(args.out, setting, seed_text(seeds), trials)


if __name__ == "__main__":
    main()
