"""The flight under way, one simulated second at a time.

The world computes a whole flight when it starts; the mission steps through it second by
second, so the operator and the filter see it unfold. :class:`FlightCursor` is that position.
Each sub-step comes in two parts that never mix: what the robot observed (its own pose and its
sensor's reading, from the flight's :class:`~harps.core.domain.flight.FlightObservation`) and
the truth about the target (for the log and the console only).
"""

from __future__ import annotations

from dataclasses import dataclass

from harps.core.domain.flight import REC_MODE, REC_TARGET_X, REC_TARGET_Y, REC_ZONE
from harps.core.sim.world import Flight


@dataclass(frozen=True)
class ObservedSecond:
    """What the robot observed during one sub-step of a flight."""

    t: float
    """Simulated time at its end."""
    dt: float
    """Its length (1 s, or less at the end of a flight)."""
    pose: tuple[float, float, float, float]
    """Drone x, y and unit heading x, y."""
    reading: int
    """The sensor's reading."""
    last: bool
    """The flight's last sub-step."""


@dataclass(frozen=True)
class Second:
    """One sub-step of a flight: the robot's observation and the target's truth."""

    observed: ObservedSecond
    """What the robot observed."""
    target: tuple[float, float, int]
    """The true target: x, y and mode."""
    zone: int
    """The true sensor zone."""


class FlightCursor:
    """Steps through one flight of the world, starting at simulated time ``start_t``."""

    def __init__(self, flight: Flight, start_t: float) -> None:
        self.flight = flight
        self.observation = flight.observation
        self.index = 0
        """Sub-steps taken so far."""
        self.time = float(start_t)
        """Simulated time of the last sub-step taken (the start before the first)."""

    @property
    def end_t(self) -> float:
        """Simulated time at which the flight ends."""
        return float(self.observation.times[-1])

    def next(self) -> Second:
        """Take the next sub-step."""
        k, seen = self.index, self.observation
        t = float(seen.times[k])
        x, y, hx, hy = (float(v) for v in seen.poses[k])
        observed = ObservedSecond(t, t - self.time, (x, y, hx, hy), int(seen.readings[k]), k == seen.steps - 1)
        row = self.flight.record[k]
        second = Second(
            observed, (float(row[REC_TARGET_X]), float(row[REC_TARGET_Y]), int(row[REC_MODE])), int(row[REC_ZONE])
        )
        self.index += 1
        self.time = t
        return second

    def target(self) -> tuple[float, float, int] | None:
        """The true target at the last sub-step taken, or None before the first."""
        if self.index == 0:
            return None
        row = self.flight.record[self.index - 1]
        return float(row[REC_TARGET_X]), float(row[REC_TARGET_Y]), int(row[REC_MODE])
