"""Which questions to offer the planner: the top K by expected information gain under the belief.

The gain of a question is the mutual information between the operator's answer and the
target's state, ``H(answer) - E_s[H(answer | s)]``, under the robot's assumed accuracy and
availability, estimated over (a systematic subsample of) the belief's particles. Offering only
the K most informative questions keeps the action space at ``moves x (1 + K)`` however many
sketches the operator makes. Questions the session withholds (about a label the operator made a
statement about in the last ``questions.recent_statement_s``) are not offered, however informative.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np
from numba import njit

from harps.core.domain.codebook import SemanticParams, relation_truths
from harps.core.domain.model import HarpsModel
from harps.core.domain.sensors import agreement
from harps.core.pomdp.belief import ParticleBelief, systematic_indices
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


@njit(cache=CACHE_KERNELS, nogil=True)
def _entropy3(a: float, b: float, c: float) -> float:
    h = 0.0
    if a > 0.0:
        h -= a * np.log(a)
    if b > 0.0:
        h -= b * np.log(b)
    if c > 0.0:
        h -= c * np.log(c)
    return h


@njit(cache=CACHE_KERNELS, nogil=True)
def question_gains(
    semantic: SemanticParams,
    states: np.ndarray,
    weights: np.ndarray,
    questions: np.ndarray,
    accuracy: float,
    availability: float,
) -> np.ndarray:
    """Expected information gain (nats) of each question id in ``questions`` under weighted ``states``."""
    out = np.empty(questions.shape[0])
    null = 1.0 - availability
    total = weights.sum()
    truth = np.empty(states.shape[0])
    for j in range(questions.shape[0]):
        relation_truths(semantic, questions[j], states, truth)
        p_yes = 0.0
        conditional = 0.0
        for i in range(states.shape[0]):
            w = weights[i] / total
            yes = availability * agreement(truth[i], accuracy)
            p_yes += w * yes
            conditional += w * _entropy3(yes, availability - yes, null)
        out[j] = max(0.0, _entropy3(p_yes, availability - p_yes, null) - conditional)
    return out


def information_gains(model: HarpsModel, belief: ParticleBelief, questions: np.ndarray | None = None) -> np.ndarray:
    """Gain of every question of the model's codebook (or of ``questions``), in nats."""
    qids = (
        np.arange(len(model.questions), dtype=np.int64) if questions is None else np.asarray(questions, dtype=np.int64)
    )
    n = min(belief.n, model.scenario.questions.gain_particles)
    if n < belief.n:
        # A deterministic systematic subsample: the same belief always offers the same questions.
        idx = systematic_indices(belief.weights, 0.5, n)
        states, weights = belief.states[idx], np.full(n, 1.0 / n)
    else:
        states, weights = belief.states, belief.weights
    human = model.human
    return question_gains(model.params.semantic, states, weights, qids, human.accuracy, human.availability)


def select_questions(
    model: HarpsModel, belief: ParticleBelief, k: int | None = None, withheld: Collection[int] = ()
) -> tuple[int, ...]:
    """The ``k`` (default: the model's K) question ids of highest gain, ascending by id, none of
    them a retired sketch's or ``withheld`` (the session's: about what the operator just stated).

    Sorting by id (not by gain) keeps the action meaning stable when the same set wins again,
    so the planner's tree survives between decisions. Ties go to the lower id.
    """
    k = model.top_k if k is None else int(k)
    if k <= 0 or not model.questions:
        return ()
    gains = information_gains(model, belief)
    askable = model.codebook.askable()
    for q in withheld:
        if 0 <= q < len(askable):
            askable[q] = False
    order = np.lexsort((np.arange(len(gains)), -gains))  # by gain descending, then id
    best = [int(q) for q in order if askable[q]][:k]  # the best k of those still askable
    return tuple(sorted(best))
