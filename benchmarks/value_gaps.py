"""How far apart are the robot's moves? A large reference search of each decision, paired by particle.

Run: ``python benchmarks/value_gaps.py [--seeds 20] [--first-seed 10001] [--reference-sims 40000]
[--budgets 2000 8000] [--tie-z 1.5 2] [--out GAPS.json]``.
Plays trials alone (no operator) as a study does. At every decision on a diffuse belief (the ones
the one-action tree makes; the close search's are left out) a root sweep of ``--reference-sims``
simulations runs from the same belief and keeps its returns particle by particle
(:attr:`SearchInfo.paired_returns`). From them, per decision:

- the gap between the two best moves, in standard deviations of their paired difference, and the
  simulations a search would need to tell them apart at two standard errors;
- how often two independent searches of a smaller budget would choose the same move: each search
  modelled as a draw of budget / moves particles from the reference rows (a bootstrap), so the
  figure at the study budget can be checked against ``decision_agreement.py``;
- what a decision of that budget loses: its choice (drawn from one half of the rows) valued on the
  other half, against the move the whole first half prefers, as a share of the best move's value.

Both for the plain search (the highest mean), for the centroid tie-break (``SessionConfig.tie_break``:
of the moves within ``--tie-z`` paired standard errors of the best, the one ending nearest the
belief's mean), so the agreement a tie-break buys is weighed against the value it gives up, and
for two fixed choices: the move nearest the belief's mean, and the belief heuristic's move.

A budget whose search would draw more than a quarter of the reference rows is not reported: the
draws would overlap too much to stand for independent searches.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from harps.cli.arguments import MAX_SIMULATIONS, OneLineParser, non_negative_int, output_file, positive_int, typed
from harps.core.domain.scenario import load_scenario
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import offer_questions
from harps.core.planning.tie_breaks import centroid_preference
from harps.core.pomdp.pomcp import POMCP, preferred_among_ties


def complete_rows(returns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sweep's rows that tried every legal group, restricted to those groups, and which
    groups those are."""
    legal = ~np.all(np.isnan(returns), axis=0)
    kept = returns[:, legal]
    return kept[~np.any(np.isnan(kept), axis=1)], legal


def highest_mean(sample: np.ndarray) -> int:
    """The plain search's choice: the move of the highest mean return."""
    return int(np.argmax(sample.mean(axis=0)))


def preferred_tie(preference: np.ndarray, z: float) -> Callable[[np.ndarray], int]:
    """The tie-broken search's choice, as ``POMCP.plan`` with a ``preference`` makes it
    (:func:`preferred_among_ties`): of the moves within ``z`` paired standard errors of the best
    mean, the most preferred."""

    def choose(sample: np.ndarray) -> int:
        pick = preferred_among_ties(sample, preference, z)
        return highest_mean(sample) if pick is None else pick

    return choose


def decision_figures(
    returns: np.ndarray,
    budgets: list[int],
    draws: int,
    rng: np.random.Generator,
    rules: dict[str, Callable[[np.ndarray], int]] | None = None,
) -> dict[str, Any] | None:
    """The figures of one decision from its paired returns (rows: particles, columns: moves), for
    each selection rule (default: the highest mean only). Each rule draws from a stream of its
    own, spawned from ``rng`` once in the rules' order, so adding a rule after the others changes
    none of their figures."""
    rows, moves = returns.shape
    if moves < 2 or rows < 8:
        return None
    rules = rules or {"highest mean": highest_mean}
    means = returns.mean(axis=0)
    best, second = np.argsort(-means)[:2]
    diff = returns[:, best] - returns[:, second]
    sd = float(diff.std(ddof=1))
    gap = float(means[best] - means[second])
    figures: dict[str, Any] = {
        "moves": moves,
        "rows": rows,
        "best_value": float(means[best]),
        "gap": gap,
        "gap_sd": gap / sd if sd > 0 else float("inf"),
        "sims_to_separate": float(moves * (2.0 * sd / gap) ** 2) if gap > 0 else float("inf"),
        "agreement": {name: {} for name in rules},
        "loss_share": {name: {} for name in rules},
    }
    halves = rng.permutation(rows)
    first, second_half = returns[halves[: rows // 2]], returns[halves[rows // 2 :]]
    held_means = second_half.mean(axis=0)
    reference_pick = highest_mean(first)
    streams = dict(zip(rules, rng.spawn(len(rules)), strict=True))
    for budget in budgets:
        n = max(2, budget // moves)
        if n > rows // 4:
            continue
        for name, choose in rules.items():
            draw = streams[name]
            picks = np.array([choose(returns[draw.integers(0, rows, n)]) for _ in range(draws)])
            counts = np.bincount(picks, minlength=moves)
            # the chance two draws pick the same move, without counting a draw against itself
            figures["agreement"][name][budget] = float((counts * (counts - 1)).sum() / (draws * (draws - 1)))
            half_picks = [choose(first[draw.integers(0, first.shape[0], n)]) for _ in range(draws)]
            loss = held_means[reference_pick] - held_means[half_picks].mean()
            figures["loss_share"][name][budget] = float(loss / abs(means[best])) if means[best] != 0 else float("nan")
    return figures


def value_gaps(
    seeds: range, reference_sims: int, budgets: list[int], draws: int, tie_z: list[float]
) -> list[dict[str, Any]]:
    """The figures of every diffuse-belief decision of ``seeds``: for the plain search and for
    the centroid tie-break at each of ``tie_z``."""
    scenario = load_scenario("default")
    config = SessionConfig(human="none", tie_break="none")  # the plain search's trials and decisions
    records: list[dict[str, Any]] = []
    for seed in seeds:
        session = Session(scenario, config, seed=seed)
        maker = session.planning.maker
        reference = dataclasses.replace(maker.config, simulations=reference_sims)
        planner = POMCP(session.model, reference, rollout=maker.rollout)
        rng = np.random.default_rng([seed, 0x6A95])  # the reference searches
        decision = 0
        while not session.finished:
            if session.action_end is None and maker.close_search_for(session.belief) is None:
                model = offer_questions(session.model, session.belief)
                planner.set_model(model)
                _, info = planner.plan(session.belief, rng, paired_returns=True)
                assert info.paired_returns is not None
                returns, legal = complete_rows(info.paired_returns)
                by_action = centroid_preference(model, session.belief, session.world.drone_node)
                by_group = np.array([by_action[model.action_groups == g].max() for g in range(len(legal))])
                node = session.world.drone_node
                densest = model.densest_move(session.belief, node, scenario.sensor.detect_m)
                is_densest = np.array(
                    [model.parts(model.action(g), node).destination == densest for g in range(len(legal))]
                )
                rules = (
                    {"highest mean": highest_mean}
                    | {f"centroid tie-break, z = {z:g}": preferred_tie(by_group[legal], z) for z in tie_z}
                    | {
                        "always the move nearest the belief's mean": preferred_tie(by_group[legal], np.inf),
                        "always the move toward the densest place": preferred_tie(is_densest[legal] * 1.0, np.inf),
                    }
                )
                # the bootstrap's own stream: the rules' draws never shift the next reference search
                bootstrap = np.random.default_rng([seed, 0xB007, decision])
                decision += 1
                figures = decision_figures(returns, budgets, draws, bootstrap, rules)
                if figures is not None:
                    records.append({"seed": seed, "t": session.time, **figures})
            session.step()
    return records


def summary(records: list[dict[str, Any]], budgets: list[int]) -> list[str]:
    """The report's lines."""
    gap_sd = np.array([r["gap_sd"] for r in records])
    sims = np.array([r["sims_to_separate"] for r in records])
    share = np.array([r["gap"] / abs(r["best_value"]) for r in records if r["best_value"] != 0])
    lines = [
        f"{len(records)} decisions on a diffuse belief; moves per decision: median"
        f" {np.median([r['moves'] for r in records]):.0f}",
        "  gap between the two best moves, in sd of their paired difference: quartiles "
        + ", ".join(f"{q:.3f}" for q in np.percentile(gap_sd, [25, 50, 75])),
        "  ... as a share of the best move's value: quartiles "
        + ", ".join(f"{q:.4f}" for q in np.percentile(share, [25, 50, 75])),
        "  simulations to separate them at 2 standard errors: quartiles "
        + ", ".join(f"{q:,.0f}" for q in np.percentile(sims, [25, 50, 75])),
    ]
    for budget in budgets:
        for name in records[0]["agreement"]:
            agree = [r["agreement"][name][budget] for r in records if budget in r["agreement"][name]]
            loss = [r["loss_share"][name][budget] for r in records if budget in r["loss_share"][name]]
            if not agree:
                lines.append(f"  {budget} simulations: over a quarter of the reference rows; raise --reference-sims")
                break
            lines.append(
                f"  {budget} simulations, {name}: two searches choose the same move {np.mean(agree):.3f}"
                f" (bootstrap, {len(agree)} decisions); value lost against the reference's move"
                f" {np.mean(loss):.4f} of the best"
            )
    return lines


_reference_sims = typed(
    int, lambda v: 1000 <= v <= MAX_SIMULATIONS, f"a whole number of simulations from 1000 to {MAX_SIMULATIONS:,}"
)
_budget = typed(
    int,
    lambda v: 100 <= v <= MAX_SIMULATIONS,
    f"a whole number of simulations from 100 (a few per move) to {MAX_SIMULATIONS:,}",
)
_draws = typed(int, lambda v: v >= 2, "a whole number of at least 2")
_z = typed(float, lambda v: math.isfinite(v) and v >= 0.0, "a number of standard errors, at least 0")


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=20, help="trials (default 20)")
    parser.add_argument("--first-seed", type=non_negative_int, default=10001, help="the first trial's seed")
    parser.add_argument("--reference-sims", type=_reference_sims, default=40000)
    parser.add_argument("--budgets", type=_budget, nargs="+", default=[2000, 8000])
    parser.add_argument(
        "--draws", type=_draws, default=200, help="bootstrap draws per decision and budget (at least 2)"
    )
    parser.add_argument(
        "--tie-z", type=_z, nargs="*", default=[1.5, 2.0], help="default_z values of the centroid tie-break"
    )
    parser.add_argument("--out", type=output_file, help="write the per-decision figures here (JSON)")
    args = parser.parse_args()
    started = time.perf_counter()
    records = value_gaps(
        range(args.first_seed, args.first_seed + args.seeds), args.reference_sims, args.budgets, args.draws, args.tie_z
    )
    if not records:
        parser.error("no decision on a diffuse belief in these seeds: give more seeds (--seeds)")
    print(
        f"seeds {args.first_seed}-{args.first_seed + args.seeds - 1}, reference {args.reference_sims} simulations"
        f" per decision ({time.perf_counter() - started:.0f} s):"
    )
    print("\n".join(summary(records, args.budgets)))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(records, f)


if __name__ == "__main__":
    main()
