"""The HARPS belief update: the generic filter's parts, sub-stepped every simulated second.

Per second of a flight the particles' targets move by the robot's model of the dynamics, the
drone's known pose is written into every particle, and the weights are multiplied by the
likelihood of that second's reading. Answers and statements multiply the weights by the
human sensor model. The rest is the generic :func:`~harps.core.pomdp.belief.posterior`:
systematic resampling when the effective sample size is low and, when every particle
contradicts the evidence (a wrong operator, say), fresh targets from the model's dynamics
prior weighted by the same evidence; if even those cannot explain it, the evidence is
discarded and the report says so. Never NaN, never empty.

Every update takes the model it is about: the model changes with each sketch and each set of
offered questions, and the filter keeps no copy of it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from harps.core.domain.codebook import SemanticParams, relation_truths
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
    MotionParams,
    move_target,
)
from harps.core.domain.flight import FlightObservation, SensorParams
from harps.core.domain.model import HarpsModel
from harps.core.domain.sensors import (
    ZONE_CAPTURED,
    agreement,
    answer_probability,
    reading_probability,
    view_zone,
)
from harps.core.pomdp.belief import FilterConfig, ParticleBelief, UpdateReport, posterior
from harps.core.pomdp.kernel import refcount_free
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _reading_likelihood(
    sensor: SensorParams,
    x: float,
    y: float,
    hx: float,
    hy: float,
    tx: float,
    ty: float,
    reading: int,
    survived: bool,
) -> float:
    """P(reading | the target at (tx, ty)) for the drone at (x, y) looking along (hx, hy).

    With ``survived`` the trial went on after this second, so the target was not in the capture
    zone (a capture would have ended it): a particle there gets likelihood 0.
    """
    zone = view_zone(x, y, hx, hy, tx, ty, sensor.cos_half_cone, sensor.capture_m, sensor.detect_m)
    if survived and zone == ZONE_CAPTURED:
        return 0.0
    return reading_probability(reading, zone, sensor.accuracy)


@refcount_free
def predict_and_weigh(
    mp: MotionParams,
    sensor: SensorParams,
    states: np.ndarray,
    dt: float,
    time: float,
    x: float,
    y: float,
    hx: float,
    hy: float,
    reading: int,
    survived: bool,
    rng: np.random.Generator,
    lik: np.ndarray,
) -> None:
    """Move every particle's target by ``dt``, set the drone pose and time, and fill ``lik`` with
    P(reading | particle) (see :func:`_reading_likelihood` for ``survived``)."""
    for i in range(states.shape[0]):
        s = states[i]
        move_target(mp, s, dt, rng)
        s[TIME] = time
        s[DRONE_X] = x
        s[DRONE_Y] = y
        lik[i] = _reading_likelihood(sensor, x, y, hx, hy, s[TARGET_X], s[TARGET_Y], reading, survived)


@njit(cache=CACHE_KERNELS, nogil=True)
def reading_likelihoods(
    sensor: SensorParams,
    states: np.ndarray,
    x: float,
    y: float,
    hx: float,
    hy: float,
    reading: int,
    survived: bool,
    lik: np.ndarray,
) -> None:
    """P(reading | particle) without moving anything (for reinvigorated candidates); ``survived`` as above."""
    for i in range(states.shape[0]):
        lik[i] = _reading_likelihood(sensor, x, y, hx, hy, states[i, TARGET_X], states[i, TARGET_Y], reading, survived)


@njit(cache=CACHE_KERNELS, nogil=True)
def answer_likelihoods(
    semantic: SemanticParams,
    states: np.ndarray,
    question: int,
    answer: int,
    accuracy: float,
    availability: float,
    lik: np.ndarray,
) -> None:
    """P(answer | particle) for a question (Yes, No or Null)."""
    relation_truths(semantic, question, states, lik)
    for i in range(states.shape[0]):
        lik[i] = answer_probability(answer, lik[i], accuracy, availability)


@njit(cache=CACHE_KERNELS, nogil=True)
def statement_likelihoods(
    semantic: SemanticParams, states: np.ndarray, question: int, holds: bool, accuracy: float, lik: np.ndarray
) -> None:
    """P(statement | particle): the operator says the question's relation holds (or not)."""
    relation_truths(semantic, question, states, lik)
    for i in range(states.shape[0]):
        agree = agreement(lik[i], accuracy)
        lik[i] = agree if holds else 1.0 - agree


def reference_likelihoods(distances: np.ndarray, named: int, scale_m: float, any_share: float) -> np.ndarray:
    """P(a statement names landmark ``named`` | particle): with probability ``any_share`` any of
    the K landmarks alike, else landmark k with weight ``exp(-d_k / scale_m)``, ``d_k`` the
    particle's target's distance from landmark k (``distances``, ``(N, K)``, as
    :meth:`Codebook.landmark_distances` gives them)."""
    d = distances
    logits = -(d - d.min(axis=1, keepdims=True)) / scale_m  # the nearest landmark at 0: no underflow
    chosen = np.exp(logits[:, named]) / np.exp(logits).sum(axis=1)
    likelihoods: np.ndarray = any_share / d.shape[1] + (1.0 - any_share) * chosen
    return likelihoods


class TargetFilter:
    """Belief updates of a HARPS mission (the model is passed to every update)."""

    def __init__(self, config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()

    def _posterior(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        states: np.ndarray,
        lik: np.ndarray,
        rng: np.random.Generator,
        score: Callable[[np.ndarray], np.ndarray],
    ) -> tuple[ParticleBelief, UpdateReport]:
        """The generic posterior, recovering from depletion with the model's prior scored by ``score``."""

        def propose(predicted: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
            fresh = model.prior_targets(predicted, rng)
            fresh_lik = score(fresh)
            return (fresh, fresh_lik) if float(fresh_lik.sum()) > 0.0 else None

        return posterior(belief, states, lik, rng, self.config, propose)

    def observe_second(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        dt: float,
        time: float,
        pose: tuple[float, float, float, float] | np.ndarray,
        reading: int,
        rng: np.random.Generator,
        *,
        survived: bool = True,
    ) -> tuple[ParticleBelief, UpdateReport]:
        """One sub-step: targets move ``dt`` seconds; the drone at ``pose`` (x, y, heading x, y) read ``reading``.

        ``survived``: the trial went on after this second, so the target was not in the capture
        zone (pass False for the second that ended a trial, or when capture does not end it).
        """
        states = belief.states.copy()
        lik = np.empty(belief.n)
        x, y, hx, hy = (float(v) for v in pose)
        predict_and_weigh(
            model.motion,
            model.sensor,
            states,
            float(dt),
            float(time),
            x,
            y,
            hx,
            hy,
            int(reading),
            bool(survived),
            rng,
            lik,
        )

        def score(fresh: np.ndarray) -> np.ndarray:
            out = np.empty(len(fresh))
            reading_likelihoods(model.sensor, fresh, x, y, hx, hy, int(reading), bool(survived), out)
            return out

        return self._posterior(model, belief, states, lik, rng, score)

    def observe_flight(
        self, model: HarpsModel, belief: ParticleBelief, flight: FlightObservation, rng: np.random.Generator
    ) -> tuple[ParticleBelief, list[UpdateReport]]:
        """Every second of a flight, then the drone's arrival at its destination."""
        reports = []
        previous = float(belief.states[0, TIME])
        last = flight.steps - 1
        for k in range(flight.steps):
            t = float(flight.times[k])
            survived = not (k == last and flight.captured)
            belief, report = self.observe_second(
                model, belief, t - previous, t, flight.poses[k], int(flight.readings[k]), rng, survived=survived
            )
            previous = t
            reports.append(report)
        if not flight.captured and not flight.timed_out:
            belief = self.arrive(model, belief, flight.destination)
        return belief, reports

    def arrive(self, model: HarpsModel, belief: ParticleBelief, node: int) -> ParticleBelief:
        """The drone's known arrival at ``node``, written into every particle."""
        states = belief.states.copy()
        states[:, DRONE_NODE] = node
        states[:, DRONE_X], states[:, DRONE_Y] = model.roads.nodes[int(node)]
        states[:, [ZONES_NONE, ZONES_DETECTED, ZONES_CAPTURED]] = 0.0
        return ParticleBelief(states, belief.weights, belief.ancestors)

    def fuse_answer(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        question: int,
        answer: int,
        rng: np.random.Generator,
        asked: np.ndarray | None = None,
    ) -> tuple[ParticleBelief, UpdateReport]:
        """The operator's Yes, No or Null to a question (an id into the model's questions).

        ``asked``: the particles' states when the question was asked, the belief then tagged (see
        :meth:`ParticleBelief.tagged`). The answer is about the target at that moment, so each
        particle is judged where its ancestor was; a particle drawn fresh since has no ancestor
        and is judged where it is now. Without ``asked``, every particle is judged where it is.
        """
        sem, h = model.params.semantic, model.human

        def score(states: np.ndarray) -> np.ndarray:
            out = np.empty(len(states))
            answer_likelihoods(sem, states, int(question), int(answer), h.accuracy, h.availability, out)
            return out

        judged = belief.states
        if asked is not None and belief.ancestors is not None:
            known = belief.ancestors >= 0
            judged = belief.states.copy()
            judged[known] = asked[belief.ancestors[known]]
        return self._posterior(model, belief, belief.states, score(np.ascontiguousarray(judged)), rng, score)

    def statement_probability(self, model: HarpsModel, belief: ParticleBelief, question: int, holds: bool) -> float:
        """How likely the belief finds it that the question's relation holds (or not, ``holds``
        False): the weighted relation model over the particles, before any statement is fused."""
        truth = np.empty(belief.n)
        relation_truths(model.params.semantic, int(question), belief.states, truth)
        p = float(belief.weights @ truth)
        return min(1.0, max(0.0, p if holds else 1.0 - p))

    def fuse_statement(
        self,
        model: HarpsModel,
        belief: ParticleBelief,
        question: int,
        holds: bool,
        hedged: bool,
        rng: np.random.Generator,
    ) -> tuple[ParticleBelief, UpdateReport]:
        """A volunteered statement that the question's relation holds (or not), perhaps hedged ("probably").

        A statement that a relation holds of a landmark also says which landmark the operator chose
        to talk about, and operators talk about the one nearest the target: with two landmarks or
        more its likelihood is multiplied by :func:`reference_likelihoods` (as the human sensor's
        ``reference_*`` settings say). A denial is not read so ("not in the Woods" is as often about
        where the robot searches as about where the target is), nor a camera's view or a point
        (see :meth:`Codebook.landmarks`).
        """
        sem = model.params.semantic
        human = model.human
        accuracy = human.statement_accuracy(hedged)
        sketch = model.codebook.sketch_index(int(question))
        landmarks = model.codebook.landmarks()
        named = landmarks.index(sketch) if sketch in landmarks else None
        by_reference = holds and named is not None and len(landmarks) >= 2 and human.reference_any < 1.0

        def score(states: np.ndarray) -> np.ndarray:
            out = np.empty(len(states))
            statement_likelihoods(sem, states, int(question), bool(holds), float(accuracy), out)
            if by_reference:
                assert named is not None
                distances = model.codebook.landmark_distances(states[:, [TARGET_X, TARGET_Y]])
                out *= reference_likelihoods(distances, named, human.reference_scale_m, human.reference_any)
            return out

        return self._posterior(model, belief, belief.states, score(belief.states), rng, score)
