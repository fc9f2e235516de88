"""Time ``analysis.load_session`` on a synthetic 600-simulated-second session log.

Run: ``python benchmarks/session_log_load.py [--seconds S] [--decision-every D] [--grid N] [--repeats R]``.
The log is written with :class:`harps.core.mission.recording.Recorder` the way a session would: every simulated
second a drone state (with its ``/drone/fix``), the truth and a belief summary; a decision with an
N x N belief grid every D seconds, most with a question answered a few seconds later; a statement
every 40 s; three sketches. Prints the file's size and message count, and the median load time
over the repeats (the first load, which imports pandas' and mcap's code paths, is not counted).
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from harps.cli.arguments import OneLineParser, positive_int
from harps.core.domain.scenario import load_scenario
from harps.core.mission.events import (
    AnswerGiven,
    BeliefGrid,
    BeliefSummary,
    Decision,
    DroneState,
    QuestionAsked,
    SketchAdded,
    StatementMade,
    TrialEnded,
    TrialStarted,
    Truth,
)
from harps.core.mission.recording import Recorder
from harps.core.provenance import software_versions

SKETCHES = {"Pond": (920.0, 720.0), "Woods": (160.0, 410.0), "Lake": (280.0, 400.0)}
"""Square sketches near the default scenario's landmarks of those names (centre x, y)."""
START_NS = 1_700_000_000_000_000_000


def _square(cx: float, cy: float, half: float) -> list[float]:
    return [cx - half, cy - half, cx + half, cy - half, cx + half, cy + half, cx - half, cy + half]


def write_log(path: Path, seconds: int, decision_every: int, grid: int, seed: int = 0) -> Path:
    """A plausible session log of ``seconds`` simulated seconds (see the module docstring)."""
    rng = np.random.default_rng(seed)
    scenario = load_scenario("default")
    meta = {
        "scenario": "default",
        "scenario_name": scenario.name,
        "seed": seed,
        "mode": "both",
        "human": "sim",
        "planner": "predictive",
        "config": {"simulations": 1000, "grid_cells": grid},
        "versions": software_versions(),
        "start_ns": str(START_NS),
    }
    decisions = questions = answers = statements = 0
    with Recorder(path, meta, start_ns=START_NS, roads=(scenario.node_array, scenario.edge_array)) as rec:
        rec.write(TrialStarted(0.0, "both", "predictive", seed, "default", "sim", 20, "pomcp"))
        for i, (label, (cx, cy)) in enumerate(SKETCHES.items()):
            square = _square(cx, cy, 40.0)
            rec.write(SketchAdded(float(i), label, square * 2, square, square, None, i + 1, "sim"))
        pending: tuple[int, int, float] | None = None
        for t in range(1, seconds + 1):
            x, y = 500 + 300 * math.cos(t / 60), 500 + 300 * math.sin(t / 60)
            tx, ty = 500 + 200 * math.cos(t / 90), 500 + 200 * math.sin(t / 90)
            rec.write(DroneState(float(t), x, y, (t * 3) % 360.0, 15.0, t // decision_every, 0, 600.0 - t))
            rec.write(Truth(float(t), tx, ty, "road", 0))
            rec.write(
                BeliefSummary(
                    float(t), tx + 5, ty - 5, 900.0, 10.0, 800.0, 41.0, 4000.0, 4000.0, 0.7, "second", 0, False, False
                )
            )
            if t % decision_every == 0:
                rec.write(
                    Decision(
                        float(t),
                        decisions,
                        decisions,
                        decisions + 1,
                        3,
                        "Is the target North of Pond?",
                        "search",
                        1000,
                        0.012,
                        9,
                        3.2,
                        [f"fly {k}: 3.{k} ({100 - k})" for k in range(5)],
                        [3, 7, 11, 15, 19],
                        3,
                        1000,
                    )
                )
                probs = rng.random(grid * grid).astype(np.float32)
                rec.write(BeliefGrid(float(t), grid, grid, 1000.0 / grid, (probs / probs.sum()).tolist()))
                rec.write(
                    BeliefSummary(
                        float(t), tx, ty, 900.0, 10.0, 800.0, 41.0, 4000.0, 4000.0, 0.7, "arrival", 0, False, False
                    )
                )
                decisions += 1
                if decisions % 10:
                    rec.write(
                        QuestionAsked(float(t), 3, "Is the target North of Pond?", decisions - 1, float(t) + 15.0)
                    )
                    questions += 1
                    pending = (3, decisions - 1, float(t))
            if pending is not None and t - pending[2] >= 3:
                rec.write(
                    AnswerGiven(
                        float(t),
                        pending[0],
                        "Is the target North of Pond?",
                        "yes",
                        t - pending[2],
                        "north",
                        "Pond",
                        0.4,
                        [0.0, 0.1, 0.4, 0.1, 0.3, 0.1],
                        tx,
                        ty,
                    )
                )
                rec.write(
                    BeliefSummary(
                        float(t), tx, ty, 900.0, 10.0, 800.0, 41.0, 4000.0, 4000.0, 0.7, "answer", 0, False, False
                    )
                )
                answers += 1
                pending = None
            if t % 40 == 0:
                rec.write(
                    StatementMade(
                        float(t),
                        "The target is near Woods",
                        "near",
                        "Woods",
                        False,
                        False,
                        "sim",
                        0.2,
                        [0.0, 0.2, 0.1, 0.4, 0.3, 0.2],
                        tx,
                        ty,
                        0.5,
                    )
                )
                rec.write(
                    BeliefSummary(
                        float(t), tx, ty, 900.0, 10.0, 800.0, 41.0, 4000.0, 4000.0, 0.7, "statement", 0, False, False
                    )
                )
                statements += 1
        rec.write(
            TrialEnded(float(seconds), "timeout", False, None, decisions, questions, answers, statements, len(SKETCHES))
        )
    return path


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=positive_int, default=600, help="simulated seconds logged (default 600)")
    parser.add_argument("--decision-every", type=positive_int, default=10, help="simulated seconds between decisions")
    parser.add_argument(
        "--grid", type=positive_int, default=40, help="belief grid cells per side (the session's default 40)"
    )
    parser.add_argument("--repeats", type=positive_int, default=5, help="timed loads (default 5)")
    args = parser.parse_args()

    from harps.analysis.session_log import load_session

    with tempfile.TemporaryDirectory() as tmp:
        path = write_log(Path(tmp) / "bench.mcap", args.seconds, args.decision_every, args.grid)
        frames = load_session(path)
        messages = int(frames["session"]["messages"].iloc[0])  # every message in the file, decoded or not
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            load_session(path)
            times.append(time.perf_counter() - start)
        size = path.stat().st_size
    print(
        f"{args.seconds} simulated s, {messages} messages ({messages / args.seconds:.1f} per simulated s), "
        f"{size / 1024:.0f} KiB, grid {args.grid}x{args.grid} every {args.decision_every} s"
    )
    print(
        f"load_session: median {statistics.median(times) * 1000:.0f} ms over {args.repeats} "
        f"(min {min(times) * 1000:.0f} ms, max {max(times) * 1000:.0f} ms)"
    )


if __name__ == "__main__":
    main()
