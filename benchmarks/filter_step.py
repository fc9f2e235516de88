"""Time one HARPS filter step: 10,000 particles, one simulated second, answers about 3 sketches.

Run: ``python benchmarks/filter_step.py [--particles N] [--repeats R]``. The step is what the
session does every simulated second while a question is answered: move every particle's
target by one second, weigh by the drone's reading, then fuse one answer about each of the
three benchmark sketches (Inside Pond, North of Town, Near Woods). Prints the median and the
10th-90th percentile over the repeats, after a warm-up.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from harps.cli.arguments import OneLineParser, particles, positive_int
from harps.core.domain.codebook import Question
from harps.core.domain.sensors import NO, YES
from harps.core.domain.target_filter import TargetFilter
from harps.core.pomdp.belief import ParticleBelief
from harps.core.studies.bench import bench_model


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=particles, default=10_000, help="belief particles (default 10,000)")
    parser.add_argument("--repeats", type=positive_int, default=200, help="timed steps (default 200)")
    args = parser.parse_args()
    model = bench_model()
    rng = np.random.default_rng(0)
    tracker = TargetFilter()
    cb = model.codebook
    answers = [
        (cb.question_id(Question("inside", "Pond")), NO),
        (cb.question_id(Question("north", "Town")), YES),
        (cb.question_id(Question("near", "Woods")), NO),
    ]
    start = model.scenario.drone.start_node
    node = model.scenario.roads.nodes[0 if start is None else start]  # the default valley draws its start: use node 0
    pose = (node[0], node[1], 1.0, 0.0)
    belief = ParticleBelief.from_model(model, args.particles, rng)
    times: dict[str, list[float]] = {"second": [], "answers": [], "step": []}
    for k in range(args.repeats + 10):
        t0 = time.perf_counter()
        belief, _ = tracker.observe_second(model, belief, 1.0, float(k + 1), pose, 0, rng)
        t1 = time.perf_counter()
        for question, answer in answers:
            belief, _ = tracker.fuse_answer(model, belief, question, answer, rng)
        t2 = time.perf_counter()
        if k >= 10:  # the first steps compile or load the kernels
            times["second"].append(t1 - t0)
            times["answers"].append(t2 - t1)
            times["step"].append(t2 - t0)
    for name, values in times.items():
        values.sort()
        p10, p90 = values[len(values) // 10], values[9 * len(values) // 10]
        print(
            f"{name:8s} median {1e3 * statistics.median(values):6.3f} ms   p10-p90 {1e3 * p10:6.3f}-{1e3 * p90:6.3f} ms"
        )


if __name__ == "__main__":
    main()
