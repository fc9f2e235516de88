"""What better decisions, or a better belief, in one regime of the belief could be worth.

Run: ``python -m benchmarks.regime_oracle --seeds 601-1000 [--regime close|spread|all]
[--spread-m 150] [--knows future|present] [--human none|sim] [--workers 2] [--out NAME.json]``;
compare the robot alone with a plain run of the same seeds (``python benchmarks/capture_runs.py
--seeds 601-1000 --out A.json``, then ``python benchmarks/capture_runs.py --compare A.json
NAME.json``), and with the operator with a run whose border no belief is inside (``--regime close
--spread-m 1e-9``, which plays the study's ``human`` arm).

The robot at the default settings, alone or (``--human sim``) with the simulated operator,
except wherever the belief is in the regime: "close", a belief of spread (``target_spread``) at
most ``--spread-m`` metres (by default the close search's domain, 150 m); "spread", every other
belief; "all", every belief. There, with ``--knows future``
(the default), the clairvoyant (:class:`harps.core.mission.policies.ClairvoyantPolicy`, which knows
the target's path) decides: the captures gained bound what any planner could gain there from the
same beliefs. With ``--knows present`` the session's own planner decides, on a belief that is the
target's true state now (:func:`present_belief`) but not its future: the captures gained are what
knowing where the target is, not where it will go, is worth.
"""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np

from benchmarks.capture_runs import outcomes, run_trials, write_results
from harps.cli.arguments import OneLineParser, output_file, positive_float, positive_int, seed_range, seed_text
from harps.core.domain.dynamics import ZONES_CAPTURED, ZONES_NONE
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.errors import SettingError
from harps.core.mission.decisions import Decisions
from harps.core.mission.policies import ClairvoyantPolicy
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import Plan, target_spread
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import SearchInfo
from harps.core.sim.world import World

Regime = Literal["close", "spread", "all"]
Knowledge = Literal["future", "present"]
Human = Literal["none", "sim"]

PRESENT_PARTICLES = 1000
"""Copies of the true state in a present belief (they differ only in the futures the search draws)."""


def present_belief(world: World, belief: ParticleBelief, n: int = PRESENT_PARTICLES) -> ParticleBelief:
    """``n`` copies of the world's true state now: the target's position, mode, road and goal, with
    ``belief``'s record of the last flight's sensor zones (the search reads no more of the truth)."""
    states = np.repeat(world.state[None, :], n, axis=0)
    zones = slice(ZONES_NONE, ZONES_CAPTURED + 1)
    states[:, zones] = belief.states[0, zones]
    return ParticleBelief.uniform(states)


class RegimeOracle(Decisions):
    """A session's decisions, with those whose belief is in ``regime`` made knowing the truth:
    by the clairvoyant (``knows="future"``), or by the session's planner on the present state."""

    def __init__(
        self,
        planning: Decisions,
        oracle: ClairvoyantPolicy,
        regime: Regime,
        spread_m: float,
        knows: Knowledge = "future",
    ) -> None:
        self.__dict__.update(planning.__dict__)  # the session's own planner, stream and state
        self.oracle = oracle
        self.regime = regime
        self.spread_m = float(spread_m)
        self.knows = knows

    def in_regime(self, belief: ParticleBelief) -> bool:
        """Whether the truth decides on ``belief``."""
        if self.regime == "all":
            return True
        close = target_spread(belief) <= self.spread_m
        return close if self.regime == "close" else not close

    def next_plan(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        codebook_version: int,
        node: int,
        may_ask: bool = True,
        withheld: frozenset[int] = frozenset(),
    ) -> Plan:
        if not self.in_regime(belief):
            return super().next_plan(model, belief, codebook_version, node, may_ask, withheld)
        if self.knows == "present":
            present = present_belief(self.oracle.world, belief)
            return super().next_plan(model, present, codebook_version, node, may_ask, withheld)
        action = model.flight_to(node, self.oracle.choose(model, belief, node))
        return Plan(action, SearchInfo.unsearched(action, model.n_actions), model, "clairvoyant")


def oracle_session(
    seed: int, regime: Regime, spread_m: float, config: SessionConfig | None = None, knows: Knowledge = "future"
) -> Session:
    """The robot on ``seed`` (``config``, by default the mission's defaults alone), with the truth
    (``knows``) deciding wherever the belief is in ``regime``. Knowing the present needs the
    re-planning planner: a plan forecast while the action flew was made without the truth."""
    config = config or SessionConfig(human="none")
    if knows == "present" and config.planner != "replan":
        raise SettingError(f"knowing the present needs planner 'replan', not {config.planner!r}")
    session = Session(load_scenario("default"), config, seed=seed)
    session.planning = RegimeOracle(session.planning, ClairvoyantPolicy(session.world), regime, spread_m, knows)
    return session


def play(job: tuple[int, Regime, float, Knowledge, Human]) -> dict[str, Any]:
    """One trial's summary."""
    seed, regime, spread_m, knows, human = job
    session = oracle_session(seed, regime, spread_m, SessionConfig(human=human), knows)
    session.run()
    return session.summary()


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=seed_range, default=range(601, 1001), help="first-last (default 601-1000, tuning seeds)"
    )
    parser.add_argument("--regime", choices=("close", "spread", "all"), default="close")
    parser.add_argument("--spread-m", type=positive_float, default=150.0, help="the regimes' border (default 150 m)")
    parser.add_argument(
        "--knows",
        choices=("future", "present"),
        default="future",
        help="future: the clairvoyant decides; present: the planner, on the target's true state now",
    )
    parser.add_argument(
        "--human",
        choices=("none", "sim"),
        default="none",
        help="none: the robot alone; sim: with the simulated operator (default none)",
    )
    parser.add_argument("--workers", type=positive_int, default=2)
    parser.add_argument("--out", type=output_file, help="write the results here (JSON, as capture_runs.py writes them)")
    args = parser.parse_args()
    started = time.perf_counter()
    jobs = [(s, args.regime, args.spread_m, args.knows, args.human) for s in args.seeds]
    trials = run_trials(play, jobs, args.workers)
    captured, never, lost = outcomes(trials)
    print(
        f"seeds {seed_text(args.seeds)}, {'with the operator' if args.human == 'sim' else 'the robot alone'},"
        f" knowing the {args.knows} on {args.regime} beliefs"
        f" (border {args.spread_m:g} m):"
        f" {captured} of {len(trials)} captured; never seen {never}, lost after a sighting {lost}"
        f" ({time.perf_counter() - started:.0f} s)"
    )
    if args.out:
        setting = {"regime": args.regime, "spread_m": args.spread_m, "knows": args.knows, "human": args.human}
        write_results(args.out, setting, seed_text(args.seeds), trials)


if __name__ == "__main__":
    main()
