"""The ground truth of a trial: the target's true dynamics and the drone, one flight at a time.

The world moves the target with the true terrain (the operator sees it; the robot does not),
and reports what the drone's sensor read every simulated second. The planner never reads it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harps.core.domain.codebook import Codebook, state_truth
from harps.core.domain.dynamics import (
    DRONE_NODE,
    MODE,
    TARGET_X,
    TARGET_Y,
    TIME,
    sample_road_targets,
)
from harps.core.domain.flight import REC_ZONE, RECORD_COLUMNS, fly, sensor_params
from harps.core.domain.model import HarpsModel, true_motion_params
from harps.core.domain.scenario import Scenario
from harps.core.domain.sensors import sample_answer, sample_reading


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


class World:
    """The true state of one trial, advanced by :meth:`fly_to`."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.rng = rng
        self.motion = true_motion_params(scenario)
        self.sensor = sensor_params(scenario.sensor.cone_deg, scenario.sensor.capture_m, scenario.sensor.detect_m,
                                    scenario.sensor.accuracy)
        self._model = HarpsModel(scenario, questions_enabled=False)  # the drone's moves and initial state
        node = scenario.drone.start_node
        state = sample_road_targets(self.motion, 1, rng, avoid=scenario.roads.nodes[node],
                                    min_distance=scenario.target.min_start_distance_m)
        self._model.initial_drone(state)
        self.state = state[0]
        self._buffer = np.zeros((self._model.max_flight_steps, RECORD_COLUMNS))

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
        """The target's true position and mode."""
        return float(self.state[TARGET_X]), float(self.state[TARGET_Y]), int(self.state[MODE])

    def moves(self) -> np.ndarray:
        """Nodes the drone can fly to from where it is."""
        row = self._model.moves[self.drone_node]
        return row[row >= 0]

    def fly_to(self, destination: int) -> Flight:
        """Fly to a neighbour or a neighbour's neighbour; the target moves on the way."""
        if destination not in set(int(d) for d in self.moves()):
            raise ValueError(f"node {destination} is not a move from node {self.drone_node}")
        d = self.scenario.drone
        speed = max(d.min_speed, d.speed_mean + d.speed_sd * self.rng.standard_normal())
        captured, timed_out, elapsed, steps = fly(
            self.motion, self.sensor, float(d.flight_time_s), self.motion.nodes, self.state, int(destination),
            float(speed), self.rng, self._buffer,
        )
        record = self._buffer[:steps].copy()
        readings = np.array([sample_reading(int(z), self.sensor.accuracy, self.rng) for z in record[:, REC_ZONE]],
                            dtype=np.int64)
        return Flight(int(destination), float(speed), record, readings, bool(captured), bool(timed_out), float(elapsed))

    def relation_truth(self, codebook: Codebook, question: int) -> float:
        """The truth model of a question at the target's true state (what a perfect operator would judge)."""
        return float(state_truth(codebook.semantic_params(), int(question), self.state))

    def answer(self, codebook: Codebook, question: int, accuracy: float, availability: float) -> int:
        """An answer drawn from the truth with the given accuracy and availability."""
        truth = self.relation_truth(codebook, question)
        return int(sample_answer(truth, float(accuracy), float(availability), self.rng))
