"""Where the robot alone misses: captures grouped by the river bank the true target kept to.

Run: ``python -m benchmarks.river_sides A.json [B.json] [--trace]`` on result files of
``benchmarks/capture_runs.py`` (the same seeds). Each seed's true target path (the world's, which
no policy changes) puts the trial in a group: the target mostly west of the river (x < 470 m) in
the trial's first 200 s, or mostly east. Prints each file's captures per group (never seen, lost
after a sighting) and, with two files, the paired comparison per group. ``--trace`` replays the
first file's trials whose target kept west and was never seen, with each file's setting, and
prints the share of the time the drone was west of the river and the belief's share west at
every decision: the README's "Where the robot alone misses".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from benchmarks.capture_runs import discordant, outcomes, results_file, scenario_of, session_config
from harps.analysis.statistics import mcnemar_exact
from harps.cli.arguments import OneLineParser
from harps.core.domain.dynamics import TARGET_X
from harps.core.domain.scenario import load_scenario
from harps.core.mission.events import DroneState
from harps.core.mission.session import Session, SessionConfig

RIVER_X = 470.0
"""West of the river: x below this (the river runs north-south between x = 450 and 494 m)."""
FIRST_SECONDS = 200
"""The part of the target's path that decides its group."""


def kept_west(seed: int) -> bool:
    """Whether the seed's true target spent most of its first :data:`FIRST_SECONDS` west of the river
    (the target's path has a random stream of its own: no policy or setting changes it)."""
    path = Session(load_scenario("default"), SessionConfig(human="none"), seed=seed).world.path[:FIRST_SECONDS]
    return bool(np.mean(path[:, TARGET_X] < RIVER_X) >= 0.5)


def trace(seeds: list[int], setting: dict[str, Any]) -> tuple[float, np.ndarray]:
    """(the share of the trials' flight seconds the drone was west of the river, from its pose each
    second, the belief's share west at each decision) over ``seeds`` played with ``setting``."""
    drone_west: list[bool] = []
    belief_west: list[float] = []
    for seed in seeds:
        session = Session(scenario_of(setting), session_config(setting), seed=seed)
        while not session.finished:
            if session.action_end is None:
                b = session.belief
                belief_west.append(float(b.weights @ (b.states[:, TARGET_X] < RIVER_X)))
            drone_west.extend(e.x < RIVER_X for e in session.step() if isinstance(e, DroneState))
    return float(np.mean(drone_west)), np.asarray(belief_west)


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "results", type=results_file, nargs="+", metavar="JSON", help="capture_runs.py result files (one or two)"
    )
    parser.add_argument("--trace", action="store_true", help="replay the first file's never-seen west trials")
    args = parser.parse_args()
    if len(args.results) > 2:
        parser.error(f"give one or two result files, got {len(args.results)}")
    runs = args.results
    names = [run["path"] for run in runs]
    if args.trace:
        for run in runs:
            if "policy" not in run.get("setting", {}):
                parser.error(f"--trace replays capture_runs.py settings, and {run['path']} has none: leave out --trace")
    trials = [{t["seed"]: t for t in run["trials"]} for run in runs]
    seeds = sorted(set.intersection(*(set(t) for t in trials)))
    if not seeds:
        parser.error("the result files share no seed")
    west = {seed: kept_west(seed) for seed in seeds}
    for side in (False, True):
        group = [s for s in seeds if west[s] == side]
        cells = []
        for path, by_seed in zip(names, trials, strict=True):
            captured, never, lost = outcomes([by_seed[s] for s in group])
            cells.append(f"{path}: {captured / max(len(group), 1):.3f} (never seen {never}, lost {lost})")
        if len(trials) == 2:
            a, b = ({s: bool(t["captured"]) for s, t in by_seed.items()} for by_seed in trials)
            only_a, only_b = discordant(a, b, group)
            cells.append(f"{only_a} vs {only_b}, McNemar p = {mcnemar_exact(only_a, only_b):.2g}")
        print(f"target mostly {'west' if side else 'east'} of the river, {len(group)} trials: " + "; ".join(cells))
    if args.trace:
        unseen_west = [s for s in seeds if west[s] and trials[0][s]["first_sighting_s"] is None]
        print(f"{len(unseen_west)} trials of {names[0]} never saw the target, which kept west; replayed:")
        for path, run, by_seed in zip(names, runs, trials, strict=True):
            drone, belief = trace(unseen_west, run["setting"])
            tenth, median, ninetieth = np.quantile(belief, [0.1, 0.5, 0.9]) if len(belief) else (np.nan,) * 3
            captured = sum(bool(by_seed[s]["captured"]) for s in unseen_west)
            print(
                f"  {path}: captured {captured}; the drone west of the river {drone:.1%} of the time; the belief's"
                f" share west at {len(belief)} decisions: median {median:.2f} (10th to 90th percentile {tenth:.2f}"
                f" to {ninetieth:.2f})"
            )


if __name__ == "__main__":
    main()
