"""The flight under way, one simulated second at a time.

The world computes a whole flight when it starts; the mission steps through it second by
second, so the operator and the filter see it unfold. :class:`FlightCursor` is that position.
"""

from __future__ import annotations

from dataclasses import dataclass

from harps.core.domain.flight import (
    REC_DRONE_X,
    REC_DRONE_Y,
    REC_HEADING_X,
    REC_HEADING_Y,
    REC_MODE,
    REC_TARGET_X,
    REC_TARGET_Y,
    REC_TIME,
    REC_ZONE,
)
from harps.core.sim.world import Flight


@dataclass(frozen=True)
class Second:
    """One sub-step of a flight: what the drone did and read, and where the target truly was."""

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
    target: tuple[float, float, int]
    """The true target: x, y and mode."""
    zone: int
    """The true sensor zone."""


class FlightCursor:
    """Steps through one flight of the world, starting at simulated time ``start_t``."""

    def __init__(self, flight: Flight, start_t: float) -> None:
        self.flight = flight
        self.index = 0
        """Sub-steps taken so far."""
        self.time = float(start_t)
        """Simulated time of the last sub-step taken (the start before the first)."""

    @property
    def end_t(self) -> float:
        """Simulated time at which the flight ends."""
        return float(self.flight.record[-1, REC_TIME])

    def next(self) -> Second:
        """Take the next sub-step."""
        row = self.flight.record[self.index]
        t = float(row[REC_TIME])
        second = Second(
            t=t,
            dt=t - self.time,
            pose=(
                float(row[REC_DRONE_X]),
                float(row[REC_DRONE_Y]),
                float(row[REC_HEADING_X]),
                float(row[REC_HEADING_Y]),
            ),
            reading=int(self.flight.readings[self.index]),
            last=self.index == len(self.flight.record) - 1,
            target=(float(row[REC_TARGET_X]), float(row[REC_TARGET_Y]), int(row[REC_MODE])),
            zone=int(row[REC_ZONE]),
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
