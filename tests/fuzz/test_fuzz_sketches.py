"""Fuzzing the sketch pipeline (points -> hull -> reduced polygon -> relation model) and the
belief update it feeds, with seeded random point sets: ordinary, degenerate and hostile ones.

Every point set becomes a sketch or a :class:`SketchError` (nothing else escapes). Every sketch's
relations are finite probabilities everywhere, and a statement and an answer about it, fused into
a small belief, leave finite, normalised weights; a collapse is flagged exactly when the evidence
left fewer effective particles than the filter's threshold.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from harps.core.domain.codebook import Codebook, Question, make_sketch
from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import load_scenario
from harps.core.domain.sensors import NO, YES
from harps.core.domain.softmax import RELATIONS
from harps.core.domain.target_filter import TargetFilter
from harps.core.errors import SketchError
from harps.core.pomdp.belief import FilterConfig, ParticleBelief
from tests.support.fuzz_budget import examples
from tests.support.outcomes import returned_or_raised

SCENARIO = load_scenario("default")
AREA = SCENARIO.area
PARTICLES = 400


def _points(rng: np.random.Generator) -> np.ndarray:
    """One random point set of a kind chosen at random."""
    n = int(rng.integers(1, 25))
    kind = rng.integers(9)
    if kind == 0:  # collinear
        t = rng.random(n)
        return np.stack([100 + 800 * t, 200 + 300 * t], axis=1)
    if kind == 1:  # duplicates
        return np.repeat(rng.uniform(0, 1000, (1, 2)), n, axis=0)
    if kind == 2:  # tiny
        return rng.uniform(500, 500 + rng.uniform(0.01, 8), (n, 2))
    if kind == 3:  # thin, like a river or a road
        t = rng.random(n)
        return np.stack([450 + rng.uniform(0, 3, n), 1000 * t], axis=1)
    if kind == 4:  # partly off the map
        return rng.uniform(-200, 1200, (n, 2))
    if kind == 5:  # not numbers
        pts = rng.uniform(0, 1000, (n, 2))
        pts[int(rng.integers(n)), int(rng.integers(2))] = rng.choice([np.nan, np.inf, -np.inf])
        return pts
    if kind == 6:  # the whole map
        return np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]])
    if kind == 7:  # nearly collinear with one point just off the line
        t = rng.random(n + 2)
        pts = np.stack([100 + 800 * t, 100 + 800 * t], axis=1)
        pts[0] += rng.uniform(-1e-6, 1e-6, 2)
        return pts
    centre = rng.uniform(50, 950, 2)  # an ordinary blob
    return np.clip(centre + rng.normal(0, rng.uniform(5, 200), (n, 2)), 0, 1000)


def test_random_sketches_become_models_or_clear_refusals_and_beliefs_stay_finite() -> None:
    rng = np.random.default_rng(7)
    filt = TargetFilter(FilterConfig())
    base = HarpsModel(SCENARIO, Codebook())
    probe = rng.uniform(-500, 1500, (300, 2))
    made = refused = collapsed = 0
    for k in range(examples(300)):
        sketch = returned_or_raised(
            SketchError, make_sketch, f"S{k}", _points(rng), SCENARIO.sketch, AREA, speed_factor=None
        )
        if isinstance(sketch, SketchError):
            refused += 1
            assert str(sketch)
            assert "\n" not in str(sketch)
            continue
        made += 1
        for rel in range(len(RELATIONS)):
            p = sketch.relations.probability(rel, probe)
            assert np.all(np.isfinite(p)), (RELATIONS[rel], sketch.vertices)
            assert np.all((p >= 0) & (p <= 1)), (RELATIONS[rel], sketch.vertices)
        codebook = Codebook().add(sketch)
        model = base.with_codebook(codebook)
        belief = ParticleBelief.from_model(model, PARTICLES, rng)
        relation = RELATIONS[int(rng.integers(len(RELATIONS)))]
        question = codebook.question_id(Question(relation, sketch.label))
        for fuse in ("statement", "answer"):
            if fuse == "statement":
                belief, report = filt.fuse_statement(model, belief, question, bool(rng.random() < 0.5), False, rng)
            else:
                belief, report = filt.fuse_answer(model, belief, question, int(rng.choice([YES, NO])), rng)
            assert np.all(np.isfinite(belief.weights))
            assert np.all(np.isfinite(belief.states))
            assert abs(belief.weights.sum() - 1.0) < 1e-9
            assert belief.n == PARTICLES
            assert np.isfinite(report.ess)
            assert report.collapsed == (
                not report.depleted
                and not report.observation_discarded
                and report.ess < filt.config.collapse_ess * PARTICLES
            )
            collapsed += report.collapsed
    assert made > 0
    assert refused > 0


def test_a_statement_that_leaves_a_few_particles_is_reported_and_refreshed() -> None:
    """A "the target is inside the Hut" credited as almost certain (a scenario refuses an assumed
    accuracy above 0.99; the filter must still cope): the few particles near the Hut carry all the
    weight, the report says so, and half the particles are redrawn from proposals that fit it."""
    rng = np.random.default_rng(3)
    hut = [[920.0, 940.0], [940.0, 940.0], [940.0, 960.0], [920.0, 960.0]]  # on the mountain road's end
    sketch = make_sketch("Hut", hut, SCENARIO.sketch, AREA)
    codebook = Codebook().add(sketch)
    certain = dataclasses.replace(SCENARIO, human=dataclasses.replace(SCENARIO.human, assumed_accuracy=1 - 1e-9))
    model = HarpsModel(certain, codebook)
    belief = ParticleBelief.from_model(model, 2000, rng)
    inside = sketch.relations.probability(0, belief.states[:, [TARGET_X, TARGET_Y]])
    survivors = np.count_nonzero(inside > 0.5)
    assert 0 < survivors < 8  # a handful of the prior's particles are in it
    filt = TargetFilter()
    question = codebook.question_id(Question("inside", "Hut"))
    belief, report = filt.fuse_statement(model, belief, question, True, False, rng)
    assert report.collapsed
    assert not report.depleted
    assert report.ess < filt.config.collapse_ess * 2000
    assert report.reinvigorated == round(filt.config.collapse_refresh * 2000)
    assert belief.n == 2000
    inside = sketch.relations.probability(0, belief.states[:, [TARGET_X, TARGET_Y]])
    assert float(belief.weights @ inside) > 0.7  # survivors and fresh particles alike fit it (the prior: 0.003)
    # more distinct particles than survived: the fresh ones are drawn, not copies of the survivors
    assert len(np.unique(belief.states[:, TARGET_X])) > survivors
