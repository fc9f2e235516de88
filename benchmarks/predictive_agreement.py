"""How often does the last observation change the next decision? Predictive against blind plans.

Run: ``python benchmarks/predictive_agreement.py [--seeds N] [--human sim|none] [--sims S]``.
Plays predictive trials. Whenever the session forecasts the next decision, two independent
blind plans are also made from the same belief and action (other random streams). At the next
decision, if it acts on a predicted plan, the script compares what the predicted plan does with
what the blind plans would have done: the destination, and destination and question. If the
predicted plan agrees with a blind one about as often as two blind plans agree with each other,
the observation rarely changes the decision beyond the search's own noise, and predictive
planning has little to gain over blind.
"""

from __future__ import annotations

import threading

import numpy as np

from harps.cli.arguments import OneLineParser, positive_int, simulations
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.mission.events import Decision
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import Allowance, DecisionMaker, Forecast, Plan, harps_search
from harps.core.pomdp.belief import ParticleBelief


class ComparingDecisionMaker(DecisionMaker):
    """The session's decision maker, which also keeps two blind plans for every forecast."""

    def __init__(self, base: DecisionMaker, seed: int) -> None:
        super().__init__(
            base.config,
            "predictive",
            base.min_branch_probability,
            base.min_branch_simulations,
            base.rollout,
            default=base.default,
            close=base.close,
            tie_break=base.tie_break,
        )
        self._blind = base.copy(kind="blind")
        self._rngs = [np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])]
        self.blind_plans: list[Plan] = []

    def forecast(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        action: int,
        rng: np.random.Generator,
        allowance: Allowance | None = None,
        cancel: threading.Event | None = None,
        withheld: frozenset[int] = frozenset(),
    ) -> Forecast:
        result = super().forecast(model, belief, action, rng, allowance, cancel, withheld)
        plans = [self._blind.forecast(model, belief, action, r, withheld=withheld).plans.get(None) for r in self._rngs]
        self.blind_plans = [p for p in plans if p is not None]
        return result


def _what(plan: Plan, node: int) -> tuple[int, int | None]:
    parts = plan.model.parts(plan.action, node)
    return parts.destination, parts.question_id


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=20, help="trials, seeds 1 to this (default 20)")
    parser.add_argument("--human", choices=("sim", "none"), default="sim")
    parser.add_argument("--sims", type=simulations, default=2000, help="simulations per decision (default 2000)")
    parser.add_argument("--select", choices=("value", "visits"), default="value", help="root action selection")
    args = parser.parse_args()
    scenario = load_scenario("default")
    config = SessionConfig(human=args.human, search=harps_search(simulations=args.sims, action_selection=args.select))
    keys = (
        "predicted = blind, move",
        "blind = blind, move",
        "predicted = blind, move and question",
        "blind = blind, move and question",
    )
    counts = dict.fromkeys(keys, 0)
    n = 0
    for seed in range(1, args.seeds + 1):
        session = Session(scenario, config, seed=seed)
        decider = ComparingDecisionMaker(session.planning.maker, seed)
        session.planning.maker = decider
        while not session.finished:
            blind = list(decider.blind_plans)
            for event in session.step():
                if not (isinstance(event, Decision) and event.source == "predicted" and len(blind) == 2):
                    continue
                node = int(event.node)
                chosen = (event.destination, None if event.question_id < 0 else event.question_id)
                b1, b2 = (_what(p, node) for p in blind)
                n += 1
                counts[keys[0]] += chosen[0] == b1[0]
                counts[keys[1]] += b1[0] == b2[0]
                counts[keys[2]] += chosen == b1
                counts[keys[3]] += b1 == b2
    print(f"{n} decisions acted on a predicted plan ({args.seeds} trials, human {args.human}, {args.sims} simulations)")
    for key in keys:
        print(f"  {key:38s} {counts[key] / n:.3f}" if n else f"  {key}: -")


if __name__ == "__main__":
    main()
