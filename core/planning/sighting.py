"""How often each move's flight would see the target the belief describes: the search's tie-break.

The one-action search values a move by how soon a chaser that knows the simulated target would
catch it after the flight, so on a spread belief the best few moves are a near tie that the
search's noise decides, and nothing in it values looking. The sighting rate does: for a sample of
the belief's particles, each particle's target path is drawn once and flown against by every move
(common random numbers), and a move scores the flight's sub-steps (a second each, the last one
shorter) with that target in view (a capture counting ``CAPTURE_WEIGHT`` times) per second of
flight, averaged over the sample.

The sample and its random stream are fixed by the belief (a systematic draw at a fixed offset, a
stream seeded from the first drawn particle's time), so two searches of one belief get the same
scores and, where their returns cannot tell the moves apart, choose the same move.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from harps.core.domain.dynamics import (
    DRONE_X,
    DRONE_Y,
    TIME,
    ZONES_CAPTURED,
    ZONES_DETECTED,
    MotionParams,
    simulate_target,
)
from harps.core.domain.flight import RECORD_COLUMNS, SensorParams, fly
from harps.core.pomdp.belief import ParticleBelief, systematic_indices
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

SAMPLE_PARTICLES = 300
"""Particles of the belief each move's flight is scored against."""
CAPTURE_WEIGHT = 3.0
"""Seconds of view a capture counts as: a flight that would intercept beats one that only looks."""
_STREAM_KEY = 0x5167
"""Mixed with the first drawn particle's time into the seed of the paths' random stream."""


@njit(cache=CACHE_KERNELS, nogil=True)
def _rates(
    mp: MotionParams,
    sensor: SensorParams,
    flight_time: float,
    particles: np.ndarray,
    destinations: np.ndarray,
    speed: float,
    capture_weight: float,
    rng: np.random.Generator,
    path: np.ndarray,
) -> np.ndarray:
    rates = np.zeros(destinations.shape[0])
    s = np.empty(particles.shape[1])
    record = np.zeros((0, RECORD_COLUMNS))  # no per-second rows
    rows = path.shape[0]
    for i in range(particles.shape[0]):
        simulate_target(mp, particles[i], rng, path, rows)
        for m in range(destinations.shape[0]):
            for j in range(s.shape[0]):
                s[j] = particles[i, j]
            _captured, _timed_out, elapsed, _steps = fly(
                mp,
                sensor,
                flight_time,
                mp.nodes,
                s,
                destinations[m],
                speed,
                rng,
                record,
                path,
                particles[i, TIME],
                rows,
            )
            if elapsed > 0.0:
                rates[m] += (s[ZONES_DETECTED] + capture_weight * s[ZONES_CAPTURED]) / elapsed
    mean_rates: np.ndarray = rates / particles.shape[0]
    return mean_rates


def sighting_rates(
    mp: MotionParams,
    sensor: SensorParams,
    flight_time: float,
    belief: ParticleBelief,
    destinations: np.ndarray,
    speed: float,
    particles: int = SAMPLE_PARTICLES,
    capture_weight: float = CAPTURE_WEIGHT,
) -> np.ndarray:
    """Sightings per second of flight, over ``particles`` of ``belief``, for a flight at ``speed``
    from the drone's position to each node of ``destinations`` (every particle holds the same
    drone position; a forecast's particles may differ in time, and each flies from its own). A
    function of the belief: the same belief always gets the same rates."""
    if len(destinations) == 0:
        return np.zeros(0)
    states = np.ascontiguousarray(belief.states[systematic_indices(belief.weights, 0.5, int(particles))])
    x, y, t = states[0, DRONE_X], states[0, DRONE_Y], states[0, TIME]
    nodes = mp.nodes
    longest = max(math.hypot(nodes[d, 0] - x, nodes[d, 1] - y) for d in destinations) / speed
    path = np.zeros((int(math.ceil(longest)) + 2, states.shape[1]))
    rng = np.random.default_rng([_STREAM_KEY, int(round(t * 1000.0))])
    dests = np.asarray(destinations, dtype=np.int64)
    return _rates(mp, sensor, float(flight_time), states, dests, float(speed), float(capture_weight), rng, path)
