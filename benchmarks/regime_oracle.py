"""What better decisions in one regime of the belief could be worth: the clairvoyant decides there.

Run: ``python -m benchmarks.regime_oracle --seeds 601-1000 [--regime close|spread] [--spread-m 150]
[--workers 2] [--out NAME.json]``; compare with a plain run of the same seeds
(``python benchmarks/capture_runs.py --seeds 601-1000 --out A.json``, then
``python benchmarks/capture_runs.py --compare A.json NAME.json``).

The robot alone at the default settings, except that wherever the belief is in the regime the
clairvoyant (:class:`harps.core.mission.policies.ClairvoyantPolicy`, which knows the target's
path) makes the decision: "close", a belief of spread (``target_spread``) at most ``--spread-m``
metres (by default the close search's domain, 150 m); "spread", every other belief. The
captures gained bound what any planner could gain there from the same beliefs: the clairvoyant
knows the target's future too, which no belief holds.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Literal

from benchmarks.capture_runs import outcomes, run_trials, seed_range, write_results
from harps.core.domain.model import HarpsModel
from harps.core.domain.predictive import Plan, target_spread
from harps.core.domain.scenario import load_scenario
from harps.core.mission.decisions import Decisions
from harps.core.mission.policies import ClairvoyantPolicy
from harps.core.mission.session import Session, SessionConfig
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import SearchInfo

Regime = Literal["close", "spread"]


class RegimeOracle(Decisions):
    """A session's decisions, with the clairvoyant making those whose belief is in ``regime``."""

    def __init__(self, planning: Decisions, oracle: ClairvoyantPolicy, regime: Regime, spread_m: float) -> None:
        self.__dict__.update(planning.__dict__)  # the session's own planner, stream and state
        self.oracle = oracle
        self.regime = regime
        self.spread_m = float(spread_m)

    def in_regime(self, belief: ParticleBelief) -> bool:
        """Whether the clairvoyant decides on ``belief``."""
        close = target_spread(belief) <= self.spread_m
        return close if self.regime == "close" else not close

    def next_plan(
        self, model: HarpsModel, belief: ParticleBelief, codebook_version: int, node: int, may_ask: bool = True
    ) -> Plan:
        if not self.in_regime(belief):
            return super().next_plan(model, belief, codebook_version, node, may_ask)
        action = model.flight_to(node, self.oracle.choose(model, belief, node))
        return Plan(action, SearchInfo.unsearched(action, model.n_actions), model, "clairvoyant")


def oracle_session(seed: int, regime: Regime, spread_m: float, config: SessionConfig | None = None) -> Session:
    """The robot alone on ``seed`` (``config``, by default the mission's defaults), with the
    clairvoyant deciding wherever the belief is in ``regime``."""
    session = Session(load_scenario("default"), config or SessionConfig(human="none"), seed=seed)
    session.planning = RegimeOracle(session.planning, ClairvoyantPolicy(session.world), regime, spread_m)
    return session


def play(job: tuple[int, Regime, float]) -> dict[str, Any]:
    """One trial's summary."""
    session = oracle_session(*job)
    session.run()
    return session.summary()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="601-1000", help="first-last (default 601-1000, tuning seeds)")
    parser.add_argument("--regime", choices=("close", "spread"), default="close")
    parser.add_argument("--spread-m", type=float, default=150.0, help="the regimes' border (default 150 m)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="write the results here (JSON, as capture_runs.py writes them)")
    args = parser.parse_args()
    if not args.spread_m > 0:
        parser.error(f"--spread-m must be positive, got {args.spread_m}")
    started = time.perf_counter()
    trials = run_trials(play, [(s, args.regime, args.spread_m) for s in seed_range(args.seeds)], args.workers)
    captured, never, lost = outcomes(trials)
    print(
        f"seeds {args.seeds}, the clairvoyant deciding on a {args.regime} belief (border {args.spread_m:g} m):"
        f" {captured} of {len(trials)} captured; never seen {never}, lost after a sighting {lost}"
        f" ({time.perf_counter() - started:.0f} s)"
    )
    if args.out:
        write_results(args.out, {"regime": args.regime, "spread_m": args.spread_m}, args.seeds, trials)


if __name__ == "__main__":
    main()
