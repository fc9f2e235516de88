"""Compiling the planner in another process, so a first start need not wait for it.

The compiled kernels are cached on disk after their first compilation, but that first one
takes tens of seconds for the planner (its search and forecast kernels) and a few for the
flight, sensor and filter kernels a mission needs to move at all. The live console starts a
:class:`PlannerWarmup` before it builds its session: a child process runs a tiny mission that
compiles every planner kernel into the shared cache, on the second core, while the console
compiles (or loads) the rest. Until the child is done, the robot flies the belief heuristic
(:meth:`PlannerWarmup.busy`); from then on it plans, loading the planner from the cache. With
a warm cache the child finishes within :data:`WARM_WAIT_S` and the first decision is planned.

Batch trials and scripted console runs never use this: they compile in process, so the same
seed gives the same run whether or not the cache was warm.
"""

from __future__ import annotations

import subprocess
import sys
import time

from harps.core.domain.scenario import load_scenario
from harps.core.mission.session import Session, SessionConfig

WARM_WAIT_S = 4.0
"""How long the first decision waits for the child (from its start) before flying the heuristic:
with a warm cache the child only imports and loads, which takes about 2-3 s."""


def compile_planner() -> None:
    """Run the tiny missions that compile (or load) every kernel a mission uses: both planner
    kinds, with the simulated operator's questions, answers, statements and sketches."""
    scenario = load_scenario("default")
    for planner in ("predictive", "replan"):
        config = SessionConfig(human="sim", planner=planner).with_budget(simulations=40, particles=200)
        session = Session(scenario, config, seed=0)
        for _ in range(60):
            if session.finished:
                break
            session.step()


class PlannerWarmup:
    """A child process compiling the planner into the kernel cache."""

    def __init__(self, argv: list[str] | None = None) -> None:
        """``argv``: the child's command line (default: this module run by this Python)."""
        self.started = time.monotonic()
        self.failed: int | None = None
        """The child's exit status when it failed (the planner then compiles in the console)."""
        self.process = subprocess.Popen(
            argv or [sys.executable, "-m", "harps.core.mission.warmup"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self._done = False

    def busy(self) -> bool:
        """True while the child is still compiling. The first call waits for it until
        :data:`WARM_WAIT_S` after its start (a warm cache is done by then)."""
        if self._done:
            return False
        try:
            self.process.wait(timeout=max(0.0, self.started + WARM_WAIT_S - time.monotonic()))
        except subprocess.TimeoutExpired:
            return True
        self._done = True  # finished, or failed: either way the planner now compiles or loads in process
        if self.process.returncode != 0:
            self.failed = self.process.returncode
        return False

    def stop(self) -> None:
        """End the child if it still runs (the console is closing)."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


if __name__ == "__main__":
    compile_planner()
