"""Console figures: map frame build time, keypress-to-screen latency while the planner runs, and
steady terminal output.

Run: ``python benchmarks/console.py [--seconds 30] [--keys 30]``.

- **Map frame build** at 160x50, in process (headless): the heatmap histogram, the frame
  drawn over the cached terrain, and the strips; every row redrawn (the worst case), then
  as a live session does it (only changed rows become new strips), with and without a fresh
  heatmap.
- **Keypress to screen**: ``harps`` runs in a real pseudo-terminal at 1x, planning for as long as
  each action takes (its default), so the planner searches in its thread nearly all the time.
  The script types one ``Q`` (a letter the console never draws otherwise) and times until a
  ``Q`` comes back on the terminal, then clears the line (ctrl+U) and waits a moment before the
  next key. When a trial ends, the next seed starts.
- **Planning per decision**: from each of those sessions' logs, the simulations behind every
  decision made after an action of 5 s or more, against the batch budget.
- **Steady output**: ``harps`` at its defaults (1x, heatmap on) in a pseudo-terminal at 160x50
  and at 80x24; bytes written per second after the first 5 s.
"""

from __future__ import annotations

import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root: the test helpers live in tests/

from harps.cli.arguments import OneLineParser, positive_float, positive_int, typed
from harps.core.mission.pacing import MAX_SPEED
from harps.core.mission.session import SessionConfig
from tests.support.pseudo_terminal import PseudoTerminal


def harps(logs: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "harps", "--seed", "1", "--log-dir", logs, *extra]


async def _map_build(frames: int) -> dict[str, Any]:
    from harps.console.app import create_app
    from harps.console.widgets import MapView
    from harps.core.mission.session import SessionConfig
    from harps.core.mission.trial import TrialSpec

    with tempfile.TemporaryDirectory() as tmp:
        spec = TrialSpec(seed=1, session=SessionConfig(human="operator"))
        app = create_app(spec.load(), spec, Path(tmp) / "b.mcap", clock="manual", start_ns=0)
        async with app.run_test(size=(160, 50)) as pilot:
            await pilot.pause()
            app.live.execute("sketch Pond 215,330 300,300 330,230 240,190")
            app.step_seconds(30)
            await pilot.pause()
            view = app.query_one(MapView)
            app.map_build_ms.clear()
            for _ in range(frames):
                view._keys = []  # forget the previous frame: every row is drawn and turned into a strip
                app.draw_map()  # manual clock: a fresh heatmap every frame
            full = list(app.map_build_ms)
            app.map_build_ms.clear()
            for _ in range(frames):
                app.draw_map()
            fresh = list(app.map_build_ms)
            app.clock = "wall"  # keep the heatmap of the last frame: what most frames of a live session do
            app._heat_at = time.monotonic()
            app.map_build_ms.clear()
            for _ in range(frames):
                app.draw_map()
            cached = list(app.map_build_ms)
            size = view.canvas_size
        app.live.close()
    return {
        "map_cells": f"{size.width}x{size.height}",
        "full_median_ms": statistics.median(full),
        "full_p95_ms": float(np.percentile(full, 95)),
        "fresh_heat_median_ms": statistics.median(fresh),
        "fresh_heat_p95_ms": float(np.percentile(fresh, 95)),
        "cached_heat_median_ms": statistics.median(cached),
    }


def _planning_per_decision(log: Path) -> list[tuple[float, int, int, str]]:
    """(length of the action planned during, simulations of the plan acted on, of the whole
    forecast, source) of every decision after the first."""
    from harps.analysis.session_log import load_session

    decisions = load_session(log)["harps/decision"]
    t = decisions.index.to_numpy(dtype=float)
    sims, forecast, source = (decisions[c].tolist() for c in ("simulations", "forecast_simulations", "source"))
    return [(float(t[k] - t[k - 1]), int(sims[k]), int(forecast[k]), str(source[k])) for k in range(1, len(t))]


def _keypress(keys: int, speed: float, sims: int | None) -> dict[str, Any]:
    """Time keys in live sessions (a new one when a trial ends); read each log's planning figures."""
    latencies: list[float] = []
    planned: list[tuple[float, int, int, str]] = []
    seed = 1
    while len(latencies) < keys:
        with tempfile.TemporaryDirectory() as tmp:
            argv = [sys.executable, "-m", "harps", "--seed", str(seed), "--log-dir", tmp, "--speed", f"{speed:g}"]
            argv += [] if sims is None else ["--sims", str(sims)]
            term = PseudoTerminal(argv, tmp, 160, 50)
            try:
                if not term.wait_for(b"fly to", 180):
                    raise SystemExit("the console did not start")
                while len(latencies) < keys:
                    time.sleep(0.3)
                    if b"questionnaire" in term.since(0.0):
                        break  # the trial ended: the result screen has the keys now
                    t0 = time.perf_counter()
                    term.write(b"Q")
                    while b"Q" not in term.since(t0) and time.perf_counter() - t0 < 5:
                        time.sleep(0.001)
                    echo = term.first_arrival(b"Q", t0)
                    if echo is None:
                        break
                    latencies.append((echo - t0) * 1000.0)
                    term.write(b"\x15")  # ctrl+U: clear the line again
            finally:
                term.close()
            planned += _planning_per_decision(next(Path(tmp).glob("session-*.mcap")))
        seed += 1
    acted = [n for length, n, _, source in planned if length >= 5.0 and source != "search"]
    forecasts = [n for length, _, n, source in planned if length >= 5.0 and source != "search"]
    return {
        "keys": keys,
        "speed": speed,
        "sims": sims,
        "median_ms": statistics.median(latencies),
        "p95_ms": float(np.percentile(latencies, 95)),
        "max_ms": max(latencies),
        "decisions": len(planned),
        "long_decisions": len(acted),
        "acted": _spread(acted),
        "forecast": _spread(forecasts),
    }


def _spread(values: list[int]) -> dict[str, float]:
    if not values:
        return {"median": 0.0, "p10": 0.0, "min": 0.0}
    return {"median": statistics.median(values), "p10": float(np.percentile(values, 10)), "min": min(values)}


def _steady(seconds: float, columns: int, rows: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        term = PseudoTerminal(harps(tmp), tmp, columns, rows)
        try:
            if not term.wait_for(b"telemetry", 180):
                raise SystemExit("the console did not start")
            start = time.perf_counter() + 5.0
            time.sleep(5.0 + seconds)
            sent = term.bytes_between(start, start + seconds)
        finally:
            term.close()
    return {"size": f"{columns}x{rows}", "seconds": seconds, "kb_per_s": sent / seconds / 1000.0}


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds", type=positive_float, default=30.0, help="steady-output window per size (default 30)"
    )
    parser.add_argument("--keys", type=positive_int, default=30, help="keypresses timed (default 30)")
    parser.add_argument("--frames", type=positive_int, default=50, help="map frames timed (default 50)")
    parser.add_argument(
        "--speed",
        type=typed(float, lambda v: 0 < v <= MAX_SPEED, f"a clock speed above 0 and at most {MAX_SPEED:g}"),
        default=1.0,
        help="clock speed of the keypress test (default 1)",
    )
    parser.add_argument(
        "--sims",
        type=positive_int,
        default=None,
        help="cap of simulations per decision in the keypress test (default none: the console plans for "
        "as long as each action takes, so the planner runs nearly all the time)",
    )
    args = parser.parse_args()
    keys = _keypress(args.keys, args.speed, args.sims)
    floor = SessionConfig().simulations
    print(
        f"keypress to screen while the planner runs ({keys['speed']:g}x, "
        f"{'anytime' if keys['sims'] is None else 'at most ' + str(keys['sims'])} simulations per decision): "
        f"median {keys['median_ms']:.0f} ms, p95 "
        f"{keys['p95_ms']:.0f} ms, max {keys['max_ms']:.0f} ms over {keys['keys']} keys   [target <= 50 ms]"
    )
    for what, figures in (("the plan acted on", keys["acted"]), ("the whole forecast", keys["forecast"])):
        print(
            f"planning per decision after an action of 5 s or more ({keys['long_decisions']} of {keys['decisions']}"
            f" decisions), {what}: median {figures['median']:,.0f} simulations ({figures['median'] / floor:.0f}x"
            f" the batch budget), p10 {figures['p10']:,.0f} ({figures['p10'] / floor:.0f}x), min "
            f"{figures['min']:,.0f} ({figures['min'] / floor:.0f}x)   [target >= 50x]"
        )
    for columns, rows in ((160, 50), (80, 24)):
        out = _steady(args.seconds, columns, rows)
        print(
            f"steady output at 1x, heatmap on, {out['size']}: {out['kb_per_s']:.1f} KB/s over {out['seconds']:.0f} s"
            "   [target <= 100 KB/s]"
        )
    # In process, last: a Textual app run here changes the environment its children would inherit.
    build = asyncio.run(_map_build(args.frames))
    print(
        f"map frame build at 160x50 ({build['map_cells']} map cells), every row redrawn: median "
        f"{build['full_median_ms']:.1f} ms (p95 {build['full_p95_ms']:.1f})   [target <= 25 ms]"
    )
    print(
        f"  as in a live session (changed rows only): fresh heatmap {build['fresh_heat_median_ms']:.1f} ms "
        f"(p95 {build['fresh_heat_p95_ms']:.1f}), cached heatmap {build['cached_heat_median_ms']:.1f} ms"
    )


if __name__ == "__main__":
    main()
