"""How long from starting the console to a moving clock, on a fresh install and after it.

Run: ``python benchmarks/first_start.py [--runs 1]``.

A fresh install has no compiled kernels cached. The script points numba's cache at an empty
folder (``NUMBA_CACHE_DIR``), starts ``harps`` in a real pseudo-terminal (120x40, 1x, its
defaults) and times until the status bar shows the clock at 2 s: the console drawn, the first
decision made (by the planner, or by the belief heuristic while the planner still compiles in
its child process, see ``harps.core.mission.warmup``) and the drone flying. Then it starts the
console again on the now warm cache and times the same. Each start is stopped with SIGHUP.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root: the test helpers live in tests/

from harps.cli.arguments import OneLineParser, positive_int
from tests.support.pseudo_terminal import PseudoTerminal

ANSI = re.compile(rb"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[@-Z\\-_]")


def time_to_moving_clock(cache: str, logs: str, timeout_s: float = 180.0) -> float:
    """Seconds from launch until the status bar reads t 2 s (inf on timeout)."""
    os.environ["NUMBA_CACHE_DIR"] = cache
    started = time.perf_counter()
    term = PseudoTerminal([sys.executable, "-m", "harps", "--seed", "1", "--log-dir", logs], cwd=logs)
    try:
        while time.perf_counter() - started < timeout_s:
            if re.search(rb"t +[2-9] s", ANSI.sub(b"", term.since(0.0))):
                return time.perf_counter() - started
            if term.proc.poll() is not None:
                raise SystemExit(f"harps exited with {term.proc.returncode}: {term.since(0.0)[-400:]!r}")
            time.sleep(0.05)
        return float("inf")
    finally:
        term.close()


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=positive_int, default=1, help="fresh-then-warm pairs")
    args = parser.parse_args()
    for run in range(args.runs):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as logs:
            fresh = time_to_moving_clock(cache, logs)
            time.sleep(2.0)  # let the warm-up child of the first start finish writing the cache
            warm = time_to_moving_clock(cache, logs)
            print(f"run {run + 1}: fresh install {fresh:.1f} s to a moving clock; warm cache {warm:.1f} s", flush=True)


if __name__ == "__main__":
    main()
