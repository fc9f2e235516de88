"""One drone macro-action, simulated second by second: the target moves and the view cone looks.

The same compiled function serves the planner's simulations and the simulated world, so both
see detections and captures along the whole flight, and the target moves for the whole action
rather than once per action. What the robot learns of a flight is a :class:`FlightObservation`:
its own pose and the sensor's reading every second; the target's true path stays in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from harps.core.domain.dynamics import (
    DRONE_NODE,
    DRONE_X,
    DRONE_Y,
    MODE,
    STATE_DIM,
    TARGET_X,
    TARGET_Y,
    TIME,
    ZONES_CAPTURED,
    ZONES_DETECTED,
    ZONES_NONE,
    MotionParams,
    move_target,
    place_target,
)
from harps.core.domain.scenario import SensorConfig
from harps.core.domain.sensors import ZONE_CAPTURED, ZONE_DETECTED, view_zone
from harps.core.pomdp.kernel import refcount_free

# Columns of a flight record row (one row per simulated sub-step).
REC_TIME, REC_DRONE_X, REC_DRONE_Y, REC_HEADING_X, REC_HEADING_Y, REC_TARGET_X, REC_TARGET_Y, REC_ZONE, REC_MODE = (
    range(9)
)
RECORD_COLUMNS = 9


class SensorParams(NamedTuple):
    """The view cone as the compiled code reads it."""

    cos_half_cone: float
    """Cosine of half the cone's width."""
    capture_m: float
    """Capture distance."""
    detect_m: float
    """Detection distance."""
    accuracy: float
    """Probability that a reading is the true zone."""


def sensor_params(sensor: SensorConfig) -> SensorParams:
    """Sensor parameters from the scenario's values."""
    return SensorParams(
        math.cos(math.radians(sensor.cone_deg / 2.0)),
        float(sensor.capture_m),
        float(sensor.detect_m),
        float(sensor.accuracy),
    )


@dataclass(frozen=True)
class FlightObservation:
    """What the robot observes of one flight: its own pose and the sensor's reading every sub-step."""

    destination: int
    """The node flown to."""
    times: np.ndarray
    """(steps,) simulated time at the end of each sub-step."""
    poses: np.ndarray
    """(steps, 4) drone x, y and unit heading x, y during each sub-step."""
    readings: np.ndarray
    """(steps,) the sensor's reading of each sub-step: none, detected or captured."""
    captured: bool
    """The target was intercepted (the mission ends with the last sub-step)."""
    timed_out: bool
    """The flight time ran out before the destination (the mission ends too)."""

    @property
    def steps(self) -> int:
        """Number of sub-steps."""
        return int(len(self.times))

    @classmethod
    def from_record(
        cls, destination: int, record: np.ndarray, readings: np.ndarray, captured: bool, timed_out: bool
    ) -> FlightObservation:
        """The robot's part of a flight record (the ``REC_*`` columns other than the target's)."""
        return cls(
            int(destination),
            record[:, REC_TIME].copy(),
            record[:, [REC_DRONE_X, REC_DRONE_Y, REC_HEADING_X, REC_HEADING_Y]].copy(),
            np.asarray(readings, dtype=np.int64),
            bool(captured),
            bool(timed_out),
        )


def no_record() -> np.ndarray:
    """An empty record buffer: :func:`fly` then keeps no per-second rows."""
    return np.zeros((0, RECORD_COLUMNS))


def no_path() -> np.ndarray:
    """An empty target path: :func:`fly` then moves the target by the dynamics."""
    return np.zeros((0, STATE_DIM))


@refcount_free
def fly(
    mp: MotionParams,
    sensor: SensorParams,
    flight_time: float,
    nodes: np.ndarray,
    s: np.ndarray,
    dest: int,
    speed: float,
    rng: np.random.Generator,
    record: np.ndarray,
    path: np.ndarray,
    path_start: float,
    path_rows: int,
) -> tuple[bool, bool, float, int]:
    """Fly the drone in ``s`` to node ``dest`` at ``speed``, the target moving every sub-step.

    The target moves along ``path`` (its first ``path_rows`` rows, from simulated time
    ``path_start``; see :func:`~harps.core.domain.dynamics.simulate_target`) while the path lasts,
    and by the dynamics ``mp`` with ``rng`` after it or without one (``path_rows`` 0).
    Writes the zone counts of the flight into ``s`` and, when ``record`` has rows, one row per
    sub-step (columns ``REC_*``). Stops at a capture or when the flight time runs out.
    Returns ``(captured, timed_out, elapsed seconds, sub-steps)``.
    """
    x0 = s[DRONE_X]
    y0 = s[DRONE_Y]
    ex = nodes[dest, 0] - x0
    ey = nodes[dest, 1] - y0
    length = math.sqrt(ex * ex + ey * ey)
    hx = ex / length if length > 0 else 0.0
    hy = ey / length if length > 0 else 1.0
    duration = length / speed
    counts_none = 0.0
    counts_detected = 0.0
    elapsed = 0.0
    steps = 0
    captured = False
    timed_out = False
    done = not duration > 0.0
    while not done:
        dt = min(1.0, duration - elapsed, flight_time - s[TIME])
        elapsed += dt
        s[TIME] += dt
        along = s[TIME] - path_start
        if along <= path_rows - 1:
            place_target(path, path_rows, s, along)
        else:
            move_target(mp, s, dt, rng)
        travelled = min(speed * elapsed, length)
        s[DRONE_X] = x0 + hx * travelled
        s[DRONE_Y] = y0 + hy * travelled
        zone = view_zone(
            s[DRONE_X],
            s[DRONE_Y],
            hx,
            hy,
            s[TARGET_X],
            s[TARGET_Y],
            sensor.cos_half_cone,
            sensor.capture_m,
            sensor.detect_m,
        )
        if steps < record.shape[0]:
            row = record[steps]
            row[REC_TIME] = s[TIME]
            row[REC_DRONE_X] = s[DRONE_X]
            row[REC_DRONE_Y] = s[DRONE_Y]
            row[REC_HEADING_X] = hx
            row[REC_HEADING_Y] = hy
            row[REC_TARGET_X] = s[TARGET_X]
            row[REC_TARGET_Y] = s[TARGET_Y]
            row[REC_ZONE] = zone
            row[REC_MODE] = s[MODE]
        steps += 1
        captured = zone == ZONE_CAPTURED
        if zone == ZONE_DETECTED:
            counts_detected += 1.0
        elif not captured:
            counts_none += 1.0
        timed_out = not captured and elapsed < duration - 1e-9 and flight_time - s[TIME] <= 1e-9
        done = captured or timed_out or elapsed >= duration - 1e-9
    if not captured and not timed_out:
        s[DRONE_X] = nodes[dest, 0]
        s[DRONE_Y] = nodes[dest, 1]
        s[DRONE_NODE] = dest
    s[ZONES_NONE] = counts_none
    s[ZONES_DETECTED] = counts_detected
    s[ZONES_CAPTURED] = 1.0 if captured else 0.0
    return captured, timed_out, elapsed, steps
