"""The HARPS belief update: the generic filter's parts, sub-stepped every simulated second.

Per second of a flight the particles' targets move by the robot's model of the dynamics, the
drone's known pose is written into every particle, and the weights are multiplied by the
likelihood of that second's reading. Answers and statements multiply the weights by the
human sensor model. Resampling is systematic when the effective sample size is low. When
every particle contradicts the evidence (a wrong operator, say), the model's reinvigoration
draws fresh targets from the dynamics prior, weighted by the same evidence; if even those
cannot explain it, the evidence is discarded and the report says so. Never NaN, never empty.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from harps.core.domain.codebook import relation_truths
from harps.core.domain.dynamics import (
    DRONE_NODE,
    DRONE_X,
    DRONE_Y,
    TARGET_X,
    TARGET_Y,
    TIME,
    ZONES_CAPTURED,
    ZONES_DETECTED,
    ZONES_NONE,
    move_target,
)
from harps.core.domain.flight import (
    REC_DRONE_X,
    REC_DRONE_Y,
    REC_HEADING_X,
    REC_HEADING_Y,
    REC_TIME,
)
from harps.core.domain.model import HarpsModel
from harps.core.domain.sensors import (
    ZONE_CAPTURED,
    agreement,
    answer_probability,
    reading_probability,
    view_zone,
)
from harps.core.pomdp.belief import (
    FilterConfig,
    ParticleBelief,
    UpdateReport,
    systematic_resample,
)
from harps.core.pomdp.kernel import refcount_free
from harps.core.sim.world import Flight


@refcount_free
def predict_and_weigh(mp, sensor, states, dt, time, x, y, hx, hy, reading, survived, rng, lik):
    """Move every particle's target by ``dt``, set the drone pose and time, and fill ``lik`` with P(reading | particle).

    With ``survived`` the trial went on after this second, so no particle's target was in the
    capture zone (a capture would have ended it): those get likelihood 0.
    """
    for i in range(states.shape[0]):
        s = states[i]
        move_target(mp, s, dt, rng)
        s[TIME] = time
        s[DRONE_X] = x
        s[DRONE_Y] = y
        zone = view_zone(x, y, hx, hy, s[TARGET_X], s[TARGET_Y], sensor.cos_half_cone, sensor.capture_m, sensor.detect_m)
        if survived and zone == ZONE_CAPTURED:
            lik[i] = 0.0
        else:
            lik[i] = reading_probability(reading, zone, sensor.accuracy)


@njit(cache=True, nogil=True)
def reading_likelihoods(sensor, states, x, y, hx, hy, reading, survived, lik):
    """P(reading | particle) without moving anything (for reinvigorated candidates); ``survived`` as above."""
    for i in range(states.shape[0]):
        zone = view_zone(x, y, hx, hy, states[i, TARGET_X], states[i, TARGET_Y], sensor.cos_half_cone, sensor.capture_m, sensor.detect_m)
        if survived and zone == ZONE_CAPTURED:
            lik[i] = 0.0
        else:
            lik[i] = reading_probability(reading, zone, sensor.accuracy)


@njit(cache=True, nogil=True)
def answer_likelihoods(semantic, states, question, answer, accuracy, availability, lik):
    """P(answer | particle) for a question (Yes, No or Null)."""
    relation_truths(semantic, question, states, lik)
    for i in range(states.shape[0]):
        lik[i] = answer_probability(answer, lik[i], accuracy, availability)


@njit(cache=True, nogil=True)
def statement_likelihoods(semantic, states, question, holds, accuracy, lik):
    """P(statement | particle): the operator says the question's relation holds (or not)."""
    relation_truths(semantic, question, states, lik)
    for i in range(states.shape[0]):
        agree = agreement(lik[i], accuracy)
        lik[i] = agree if holds else 1.0 - agree


class TargetFilter:
    """Belief updates of a HARPS trial; ``model`` may be replaced when the codebook changes."""

    def __init__(self, model: HarpsModel, config: FilterConfig | None = None) -> None:
        self.model = model
        self.config = config or FilterConfig()

    # -- the parts -------------------------------------------------------------------------

    def _finish(
        self,
        belief: ParticleBelief,
        states: np.ndarray,
        lik: np.ndarray,
        rng: np.random.Generator,
        recover: Callable[[np.ndarray], np.ndarray],
    ) -> tuple[ParticleBelief, UpdateReport]:
        """Reweight by ``lik``; on depletion score fresh particles with ``recover``; resample on low ESS."""
        weights = belief.weights * lik
        total = float(weights.sum())
        evidence = total
        depleted = not total > 0.0
        reinvigorated = 0
        discarded = False
        if depleted:
            fresh = self.model.reinvigorate(states, 0, 0, rng)
            fresh_lik = recover(fresh)
            if float(fresh_lik.sum()) > 0.0:
                states, weights, reinvigorated = fresh, fresh_lik, len(fresh)
            else:
                weights, discarded = belief.weights.copy(), True
            total = float(weights.sum())
        posterior = ParticleBelief(states, weights / total)
        ess = posterior.ess()
        resampled = ess < self.config.resample_threshold * posterior.n
        if resampled:
            posterior = systematic_resample(posterior, rng)
        return posterior, UpdateReport(ess, evidence, resampled, depleted, reinvigorated, discarded)

    def observe_second(
        self,
        belief: ParticleBelief,
        dt: float,
        time: float,
        pose: tuple[float, float, float, float],
        reading: int,
        rng: np.random.Generator,
        *,
        survived: bool = True,
    ) -> tuple[ParticleBelief, UpdateReport]:
        """One sub-step: targets move ``dt`` seconds; the drone at ``pose`` (x, y, heading x, y) read ``reading``.

        ``survived``: the trial went on after this second, so the target was not in the capture
        zone (pass False for the second that ended a trial, or when capture does not end it).
        """
        m = self.model
        states = belief.states.copy()
        lik = np.empty(belief.n)
        x, y, hx, hy = (float(v) for v in pose)
        predict_and_weigh(m.motion, m.sensor, states, float(dt), float(time), x, y, hx, hy, int(reading), bool(survived),
                          rng, lik)

        def recover(fresh: np.ndarray) -> np.ndarray:
            out = np.empty(len(fresh))
            reading_likelihoods(m.sensor, fresh, x, y, hx, hy, int(reading), bool(survived), out)
            return out

        return self._finish(belief, states, lik, rng, recover)

    def observe_flight(self, belief: ParticleBelief, flight: Flight, rng: np.random.Generator) -> tuple[ParticleBelief, list[UpdateReport]]:
        """Every second of a flight, then the drone's arrival at its destination."""
        reports = []
        previous = float(belief.states[0, TIME])
        last = len(flight.record) - 1
        for k, (row, reading) in enumerate(zip(flight.record, flight.readings)):
            pose = (row[REC_DRONE_X], row[REC_DRONE_Y], row[REC_HEADING_X], row[REC_HEADING_Y])
            survived = not (k == last and flight.captured)
            belief, report = self.observe_second(belief, row[REC_TIME] - previous, row[REC_TIME], pose, int(reading), rng,
                                                 survived=survived)
            previous = float(row[REC_TIME])
            reports.append(report)
        if not flight.captured and not flight.timed_out:
            belief = self.arrive(belief, flight.destination)
        return belief, reports

    def arrive(self, belief: ParticleBelief, node: int) -> ParticleBelief:
        """The drone's known arrival at ``node``, written into every particle."""
        states = belief.states.copy()
        states[:, DRONE_NODE] = node
        states[:, DRONE_X], states[:, DRONE_Y] = self.model.scenario.roads.nodes[int(node)]
        states[:, [ZONES_NONE, ZONES_DETECTED, ZONES_CAPTURED]] = 0.0
        return ParticleBelief(states, belief.weights)

    def fuse_answer(
        self, belief: ParticleBelief, question: int, answer: int, rng: np.random.Generator
    ) -> tuple[ParticleBelief, UpdateReport]:
        """The operator's Yes, No or Null to a question (an id into the model's questions)."""
        m = self.model
        h = m.scenario.human
        sem = m.params.semantic
        lik = np.empty(belief.n)
        answer_likelihoods(sem, belief.states, int(question), int(answer), h.assumed_accuracy, h.assumed_availability, lik)

        def recover(fresh: np.ndarray) -> np.ndarray:
            out = np.empty(len(fresh))
            answer_likelihoods(sem, fresh, int(question), int(answer), h.assumed_accuracy, h.assumed_availability, out)
            return out

        return self._finish(belief, belief.states, lik, rng, recover)

    def fuse_statement(
        self, belief: ParticleBelief, question: int, holds: bool, accuracy: float, rng: np.random.Generator
    ) -> tuple[ParticleBelief, UpdateReport]:
        """A volunteered statement that the question's relation holds (or not), credited with ``accuracy``."""
        sem = self.model.params.semantic
        lik = np.empty(belief.n)
        statement_likelihoods(sem, belief.states, int(question), bool(holds), float(accuracy), lik)

        def recover(fresh: np.ndarray) -> np.ndarray:
            out = np.empty(len(fresh))
            statement_likelihoods(sem, fresh, int(question), bool(holds), float(accuracy), out)
            return out

        return self._finish(belief, belief.states, lik, rng, recover)
