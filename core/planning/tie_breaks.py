"""How a search breaks ties among moves its returns cannot tell apart: a score per action at a
node (higher preferred), by what the move's flight would see or by where it ends."""

from __future__ import annotations

import numpy as np

from harps.core.domain.model import HarpsModel, target_moments
from harps.core.planning.sighting import sighting_rates
from harps.core.pomdp.belief import ParticleBelief


def centroid_preference(model: HarpsModel, belief: ParticleBelief, node: int) -> np.ndarray:
    """A score per action at ``node`` for breaking the search's ties (higher preferred): minus
    the distance from the move's destination to the belief's mean position; empty move slots
    score below every real move (the planner takes finite scores only). Of the cheap tie-breakers
    it gives up the least of the search's value (decision record 007)."""
    mean, _ = target_moments(belief)
    row = model.moves[int(node)]
    return _per_action(model, row, -np.hypot(*(model.roads.nodes[row[row >= 0]] - mean).T))


def sighting_preference(model: HarpsModel, belief: ParticleBelief, node: int) -> np.ndarray:
    """A score per action at ``node`` for breaking the search's ties (higher preferred): the
    rate at which the move's flight would see the belief's target
    (:func:`~harps.core.planning.sighting.sighting_rates`, at the mean flight speed); the
    questions under a move share its score, and empty move slots score below every real move."""
    row = model.moves[int(node)]
    drone = model.scenario.drone
    speed = max(float(drone.min_speed), float(drone.speed_mean))  # as a flight's speed is drawn
    rates = sighting_rates(model.motion, model.sensor, float(drone.flight_time_s), belief, row[row >= 0], speed)
    return _per_action(model, row, rates)


def _per_action(model: HarpsModel, row: np.ndarray, move_scores: np.ndarray) -> np.ndarray:
    """Scores of the real moves in ``row`` (a node's -1 padded move slots) spread over every
    action: each question variant gets its move's score, an empty slot one below the lowest."""
    score = np.full(row.shape[0], move_scores.min() - 1.0)
    score[row >= 0] = move_scores
    return np.repeat(score, model.slots)
