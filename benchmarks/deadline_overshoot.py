"""How far past its deadline, and how long after a cancel, a POMCP search runs (RockSample(7,8)).

    .venv/bin/python benchmarks/deadline_overshoot.py [--searches N] [--json]

For each deadline, N searches from the initial belief with no simulation cap: the median and
maximum overshoot (elapsed - deadline) and the simulations done. Then N searches in a worker
thread, cancelled from the main thread after 20 ms: the median and maximum latency from
setting the event to the search returning.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np

from harps.cli.arguments import OneLineParser, positive_int
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.pomcp import POMCP, PlannerConfig
from harps.core.pomdp.problems.rocksample import RockSample

DEADLINES_S = (0.01, 0.05, 0.2)


def measure(searches: int) -> list[dict[str, float]]:
    """Overshoot statistics per deadline."""
    model = RockSample()
    rows = []
    for deadline in DEADLINES_S:
        planner = POMCP(
            model, PlannerConfig(simulations=None, time_limit_s=deadline, exploration=20.0, reuse_tree=False)
        )
        planner.warm_up()
        over, sims = [], []
        for seed in range(searches):
            rng = np.random.default_rng(seed)
            belief = ParticleBelief.from_model(model, 10_000, rng)
            _, info = planner.plan(belief, rng)
            over.append(info.elapsed_s - deadline)
            sims.append(info.simulations)
        rows.append(
            {
                "deadline_ms": 1e3 * deadline,
                "overshoot_ms_median": 1e3 * float(np.median(over)),
                "overshoot_ms_max": 1e3 * float(np.max(over)),
                "simulations_median": int(np.median(sims)),
            }
        )
    return rows


def cancel_latency(searches: int) -> dict[str, float]:
    """Seconds from ``cancel.set()`` to the planner returning, over ``searches`` searches."""
    model = RockSample()
    planner = POMCP(model, PlannerConfig(simulations=None, time_limit_s=30.0, exploration=20.0, reuse_tree=False))
    planner.warm_up()
    latencies = []
    for seed in range(searches):
        rng = np.random.default_rng(seed)
        belief = ParticleBelief.from_model(model, 10_000, rng)
        cancel = threading.Event()
        worker = threading.Thread(target=planner.plan, args=(belief, rng), kwargs={"cancel": cancel})
        worker.start()
        time.sleep(0.02)
        t0 = time.perf_counter()
        cancel.set()
        worker.join()
        latencies.append(time.perf_counter() - t0)
    return {"cancel_ms_median": 1e3 * float(np.median(latencies)), "cancel_ms_max": 1e3 * float(np.max(latencies))}


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--searches", type=positive_int, default=50, help="searches per deadline (default 50)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = measure(args.searches)
    for r in rows:
        print(
            f"deadline {r['deadline_ms']:6.1f} ms: overshoot median {r['overshoot_ms_median']:.3f} ms,"
            f" max {r['overshoot_ms_max']:.3f} ms; {r['simulations_median']} simulations"
        )
    cancel = cancel_latency(args.searches)
    print(f"cancel: latency median {cancel['cancel_ms_median']:.3f} ms, max {cancel['cancel_ms_max']:.3f} ms")
    if args.json:
        print(json.dumps({"deadlines": rows, "cancel": cancel}))


if __name__ == "__main__":
    main()
