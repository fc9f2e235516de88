"""The ground truth of a trial: the target's true path and the drone, one flight at a time.

The world moves the target with the true terrain (the operator sees it; the robot does not),
whole second by whole second from the start, with a random stream of its own: the target's path
of a seed is the same whatever the robot does, so two policies met on one seed chase the same
target. Between whole seconds the target is interpolated. The drone's flight speeds and the
sensor's noise have streams of their own too. The world shares the laws of motion and sensing
with the robot's model (:mod:`harps.core.domain.dynamics`, :mod:`~harps.core.domain.flight`) but
none of the model's beliefs: what the robot learns of a flight is its
:class:`~harps.core.domain.flight.FlightObservation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from harps.core.domain.dynamics import (
    DRONE_NODE,
    MODE,
    STATE_DIM,
    TARGET_X,
    TARGET_Y,
    TIME,
    MotionParams,
    motion_params,
    place_target,
    sample_road_targets,
    simulate_target,
    start_drone,
)
from harps.core.domain.flight import REC_ZONE, RECORD_COLUMNS, FlightObservation, fly, sensor_params
from harps.core.domain.roadmap import RoadMap
from harps.core.domain.scenario import Scenario
from harps.core.domain.sensors import sample_reading


def true_motion_params(scenario: Scenario) -> MotionParams:
    """The target's true dynamics: walking speed scaled by the true terrain."""
    regions = [r for r in scenario.regions if r.foot_speed != 1.0]
    return motion_params(
        RoadMap.of(scenario),
        scenario.target,
        scenario.area,
        [np.asarray(r.polygon, dtype=np.float64) for r in regions],
        [r.foot_speed for r in regions],
    )


class WorldStreams(NamedTuple):
    """The world's independent random streams."""

    start: np.random.Generator
    """The drone's start, when the scenario draws it."""
    target: np.random.Generator
    """The target's start and motion."""
    drone: np.random.Generator
    """Each flight's speed."""
    sensor: np.random.Generator
    """Each reading's noise."""

    @classmethod
    def of(cls, streams: dict[str, np.random.Generator]) -> WorldStreams:
        """The world's streams among a session's (:func:`harps.core.pomdp.seeding.spawn_streams`)."""
        return cls(streams["world"], streams["target"], streams["drone"], streams["sensor"])


@dataclass(frozen=True)
class Flight:
    """What happened during one macro-action in the true world."""

    destination: int
    """Node flown to."""
    speed: float
    """Flight speed, m/s."""
    record: np.ndarray
    """(steps, RECORD_COLUMNS) per sub-step: time, drone x, y, heading x, y, target x, y, true zone, target mode."""
    readings: np.ndarray
    """(steps,) the sensor's noisy reading each sub-step."""
    captured: bool
    """The target was captured (the trial ends)."""
    timed_out: bool
    """The flight time ran out."""
    elapsed: float
    """Seconds the flight took."""

    @property
    def observation(self) -> FlightObservation:
        """What the robot observes of this flight (no truth about the target)."""
        return FlightObservation.from_record(
            self.destination, self.record, self.readings, self.captured, self.timed_out
        )


class World:
    """The true state of one trial, advanced by :meth:`fly_to`."""

    def __init__(self, scenario: Scenario, streams: WorldStreams) -> None:
        self.scenario = scenario
        self.streams = streams
        self.roads = RoadMap.of(scenario)
        self.motion = true_motion_params(scenario)
        self.sensor = sensor_params(scenario.sensor)
        start = scenario.drone.start_node
        self.start_node = int(streams.start.integers(len(self.roads.nodes))) if start is None else int(start)
        """Where the drone starts: the scenario's node, or one drawn for this trial."""
        state = sample_road_targets(
            self.motion,
            1,
            streams.target,
            avoid=tuple(self.roads.nodes[self.start_node]),
            min_distance=scenario.target.min_start_distance_m,
        )
        start_drone(state, self.start_node, self.roads)
        self.state = state[0]
        self.path = np.zeros((int(math.ceil(scenario.drone.flight_time_s)) + 1, STATE_DIM))
        """The target's true state at every whole second of the flight time (row k: after k seconds)."""
        simulate_target(self.motion, self.state, streams.target, self.path, len(self.path))
        self._buffer = np.zeros((self.roads.flight_steps(scenario.drone.min_speed), RECORD_COLUMNS))

    @property
    def time(self) -> float:
        """Simulated seconds since the start."""
        return float(self.state[TIME])

    @property
    def drone_node(self) -> int:
        """The intersection the drone stands at (between flights)."""
        return int(self.state[DRONE_NODE])

    @property
    def target(self) -> tuple[float, float, int]:
        """The target's true position and mode now."""
        return float(self.state[TARGET_X]), float(self.state[TARGET_Y]), int(self.state[MODE])

    def target_at(self, t: float) -> tuple[float, float, int]:
        """The target's true position and mode at simulated time ``t`` (past or future)."""
        s = np.zeros(STATE_DIM)
        place_target(self.path, len(self.path), s, float(min(max(t, 0.0), len(self.path) - 1)))
        return float(s[TARGET_X]), float(s[TARGET_Y]), int(s[MODE])

    def moves(self) -> np.ndarray:
        """Nodes the drone can fly to from where it is."""
        return self.roads.destinations(self.drone_node)

    def fly_to(self, destination: int) -> Flight:
        """Fly to a neighbour or a neighbour's neighbour; the target moves along its path on the way."""
        if destination not in {int(d) for d in self.moves()}:
            raise ValueError(f"node {destination} is not a move from node {self.drone_node}")
        d = self.scenario.drone
        speed = max(d.min_speed, d.speed_mean + d.speed_sd * self.streams.drone.standard_normal())
        captured, timed_out, elapsed, steps = fly(
            self.motion, self.sensor, float(d.flight_time_s), self.motion.nodes, self.state, int(destination),
            float(speed), self.streams.target, self._buffer, self.path, 0.0, len(self.path),
        )  # fmt: skip
        record = self._buffer[:steps].copy()
        readings = np.array(
            [sample_reading(int(z), self.sensor.accuracy, self.streams.sensor) for z in record[:, REC_ZONE]],
            dtype=np.int64,
        )
        return Flight(int(destination), float(speed), record, readings, bool(captured), bool(timed_out), float(elapsed))
