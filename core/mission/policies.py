"""Baseline policies: what the planner is measured against.

- ``random``: a uniformly random move, never a question (the floor any planner must clear).
- ``heuristic``: fly toward the belief's densest place: the intersection with the most belief
  within the detection range, by the move ending nearest it (a simple belief follower).
- ``clairvoyant``: knows the target's true path and the drone's next flight speeds, and searches
  every sequence of up to three moves for the earliest capture, flying them through the same
  compiled flight the world uses; beyond that horizon it heads for the move that ends nearest
  the target. Nothing it is given can be known by a real robot: it is an upper bound.

None of them asks a question. Each decides from what it is given; the mission logs its
decisions like the planner's, with no search behind them.
"""

from __future__ import annotations

import copy
from typing import Literal, Protocol

import numpy as np

from harps.core.domain.dynamics import DRONE_NODE, DRONE_X, DRONE_Y, TIME
from harps.core.domain.flight import fly, no_record
from harps.core.domain.model import HarpsModel
from harps.core.pomdp.belief import ParticleBelief
from harps.core.sim.world import World

PolicyName = Literal["pomcp", "random", "heuristic", "clairvoyant"]
BaselineName = Literal["random", "heuristic", "clairvoyant"]
POLICIES: tuple[str, ...] = ("pomcp", "random", "heuristic", "clairvoyant")
"""Every policy a mission can fly: the planner, then the baselines."""


class Baseline(Protocol):
    """A policy that picks the next move without a search."""

    name: BaselineName

    def choose(self, model: HarpsModel, belief: ParticleBelief, node: int) -> int:
        """The destination node to fly to from ``node``."""
        ...


class RandomPolicy:
    """A uniformly random move."""

    name: BaselineName = "random"

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def choose(self, model: HarpsModel, belief: ParticleBelief, node: int) -> int:
        moves = model.roads.destinations(node)
        return int(moves[int(self.rng.integers(len(moves)))])


class HeuristicPolicy:
    """Toward the intersection with the most belief within ``radius_m`` (ties: the lower node id)."""

    name: BaselineName = "heuristic"

    def __init__(self, radius_m: float) -> None:
        self.radius_m = float(radius_m)

    def choose(self, model: HarpsModel, belief: ParticleBelief, node: int) -> int:
        return model.densest_move(belief, node, self.radius_m)


class ClairvoyantPolicy:
    """The earliest capture within ``depth`` moves, knowing the target's path and the next speeds."""

    name: BaselineName = "clairvoyant"

    def __init__(self, world: World, depth: int = 3) -> None:
        self.world = world
        self.depth = int(depth)
        self._record = no_record()

    def _speeds(self) -> list[float]:
        """The speeds of the next ``depth`` flights: the world's own draws, read ahead from a copy of its stream."""
        d = self.world.scenario.drone
        ahead = copy.deepcopy(self.world.streams.drone)
        return [max(d.min_speed, d.speed_mean + d.speed_sd * ahead.standard_normal()) for _ in range(self.depth)]

    def choose(self, model: HarpsModel, belief: ParticleBelief, node: int) -> int:
        w = self.world
        speeds = self._speeds()
        flight_time = float(w.scenario.drone.flight_time_s)

        def best(state: np.ndarray, level: int) -> tuple[float, float, int]:
            """(capture time or inf, distance left at the horizon, first destination) of the best sequence."""
            here = int(round(state[DRONE_NODE]))
            found = (np.inf, np.inf, -1)
            for dest in w.roads.destinations(here):
                s = state.copy()
                captured, timed_out, _, _ = fly(
                    w.motion, w.sensor, flight_time, w.motion.nodes, s, int(dest), speeds[level], w.streams.target,
                    self._record, w.path, 0.0, len(w.path),
                )  # fmt: skip
                if captured:
                    outcome = (float(s[TIME]), 0.0, int(dest))
                elif timed_out or level + 1 == self.depth:
                    x, y, _ = w.target_at(float(s[TIME]))
                    outcome = (np.inf, float(np.hypot(s[DRONE_X] - x, s[DRONE_Y] - y)), int(dest))
                else:
                    t, left, _ = best(s, level + 1)
                    outcome = (t, left, int(dest))
                if outcome[:2] < found[:2]:
                    found = outcome
            return found

        return best(w.state.copy(), 0)[2]


def make_baseline(name: str, rng: np.random.Generator, world: World) -> Baseline:
    """The baseline policy called ``name`` (not "pomcp": the planner is no baseline)."""
    if name == "random":
        return RandomPolicy(rng)
    if name == "heuristic":
        return HeuristicPolicy(world.scenario.sensor.detect_m)
    if name == "clairvoyant":
        return ClairvoyantPolicy(world)
    raise ValueError(f"no baseline policy called {name!r}")
