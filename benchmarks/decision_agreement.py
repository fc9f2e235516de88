"""Can the search separate the robot's moves? Two independent searches of each decision, compared.

Run: ``python benchmarks/decision_agreement.py [--seeds 20] [--first-seed 1] [--sims 2000] [--human none|sim]
[--tie-break sighting|centroid|none] [--default-move heuristic --tie-break none] [--no-close-search]
[--set default_z=3]``.
Plays trials as a study does; at every decision two more searches are made from the same belief
and model, with the same budget and settings but their own random streams. The figure is how
often the two choose the same move (the destination) and the same action (move and question).
Two searches that agree rarely are choosing by their own noise: the decision is a draw.
"""

from __future__ import annotations

import time

import numpy as np

from harps.cli.arguments import OneLineParser, non_negative_int, positive_int, simulations
from harps.core.domain.scenario import load_scenario
from harps.core.errors import SettingError
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import TIE_BREAKS, CloseSearch, harps_search
from harps.core.pomdp.pomcp import PlannerConfig


def agreement(config: SessionConfig, seeds: range) -> dict[str, float]:
    """The agreement figures over the decisions of ``seeds``."""
    scenario = load_scenario("default")
    same_move = same_action = decisions = close_decisions = close_same = 0
    started = time.perf_counter()
    for seed in seeds:
        session = Session(scenario, config, seed=seed)
        maker = session.planning.maker
        twins = [maker.copy() for _ in range(2)]
        rngs = [np.random.default_rng([seed, 0xA6, k]) for k in range(2)]
        while not session.finished:
            if session.action_end is None:  # between actions: this step decides
                node = session.world.drone_node
                plans = [m.plan_now(session.model, session.belief, r) for m, r in zip(twins, rngs, strict=True)]
                parts = [p.model.parts(p.action, node) for p in plans]
                decisions += 1
                same_move += parts[0].destination == parts[1].destination
                if maker.close_search_for(session.belief) is not None:
                    close_decisions += 1
                    close_same += parts[0].destination == parts[1].destination
                same_action += (parts[0].destination, parts[0].question_id) == (
                    parts[1].destination,
                    parts[1].question_id,
                )
            session.step()
    return {
        "decisions": decisions,
        "same_move": same_move / decisions,
        "same_action": same_action / decisions,
        "close_decisions": close_decisions,
        "close_same_move": close_same / close_decisions if close_decisions else float("nan"),
        "seconds": time.perf_counter() - started,
    }


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=20, help="trials (default 20)")
    parser.add_argument("--first-seed", type=non_negative_int, default=1, help="the first trial's seed (default 1)")
    parser.add_argument(
        "--sims", type=simulations, default=None, help="simulations per decision (default: the mission's)"
    )
    parser.add_argument("--human", choices=("none", "sim"), default="none")
    parser.add_argument(
        "--default-move",
        choices=("none", "heuristic"),
        default="none",
        help="a move each search keeps unless it finds a better one (SessionConfig.default_move)",
    )
    parser.add_argument(
        "--tie-break",
        choices=TIE_BREAKS,
        default=SessionConfig.tie_break,
        help="how each search chooses among moves it cannot tell apart (SessionConfig.tie_break)",
    )
    parser.add_argument(
        "--no-close-search",
        action="store_true",
        help="search a concentrated belief like any other (SessionConfig.close_search = None)",
    )
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="PlannerConfig fields to change, e.g. exploration=30 action_selection=visits",
    )
    args = parser.parse_args()
    changes = parser.field_changes("--set", args.set, PlannerConfig)
    if args.sims is not None:
        changes["simulations"] = args.sims
    try:
        config = SessionConfig(
            human=args.human,
            search=harps_search(**changes),
            default_move=args.default_move,
            tie_break=args.tie_break,
            close_search=None if args.no_close_search else CloseSearch(),
        )
    except (SettingError, TypeError, ValueError) as exc:
        parser.error(str(exc))
    result = agreement(config, range(args.first_seed, args.first_seed + args.seeds))
    print(
        f"{result['decisions']} decisions over {args.seeds} trials (seeds {args.first_seed}-"
        f"{args.first_seed + args.seeds - 1}, human {args.human}, default move {args.default_move},"
        f" tie-break {args.tie_break},"
        f" search {config.search}):"
    )
    print(f"  two searches choose the same move:   {result['same_move']:.3f}")
    print(f"  ... the same move and question:      {result['same_action']:.3f}")
    if config.close_search is not None:
        print(
            f"  ... of the {result['close_decisions']} decisions on a concentrated belief (the close search):"
            f" {result['close_same_move']:.3f}"
        )
    print(f"  ({result['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
