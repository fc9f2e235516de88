"""Sketch geometry and softmax relation models: the paper's example, invariance, answer regions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harps.core.domain.codebook import Codebook, make_sketch, relation_truth, relation_truths
from harps.core.domain.dynamics import MODE, ROAD, STATE_DIM, TARGET_X, TARGET_Y
from harps.core.domain.geometry import (
    convex_hull,
    distance_to_polygon,
    distances_to_polygon,
    minimum_width,
    reduce_hull,
    signed_area,
)
from harps.core.domain.scenario import Area, SketchConfig
from harps.core.domain.softmax import EAST, INSIDE, NEAR, NORTH, RELATIONS, SOUTH, WEST
from harps.core.errors import SketchError

CONFIG = SketchConfig()
AREA = Area(1000.0, 1000.0)


def rough_rectangle(rng: np.random.Generator, n: int = 661) -> np.ndarray:
    """A hand-drawn-looking stroke around a 300 x 160 m rectangle at (350, 420): jittered perimeter points."""
    corners = np.array([[350.0, 420.0], [650.0, 420.0], [650.0, 580.0], [350.0, 580.0]])
    t = np.sort(rng.random(n)) * 4.0
    side = np.minimum(t.astype(int), 3)
    frac = t - side
    start, end = corners[side], corners[(side + 1) % 4]
    stroke: np.ndarray = start + frac[:, None] * (end - start) + rng.normal(0.0, 4.0, (n, 2))
    return stroke


def test_paper_example_rough_rectangle_reduces_to_its_corners() -> None:
    pts = rough_rectangle(np.random.default_rng(3))
    assert len(pts) == 661
    hull = convex_hull(pts)
    assert len(hull) > 8  # the paper's stroke gave 21 hull vertices
    reduced = reduce_hull(hull, 4)
    assert len(reduced) == 4
    corners = np.array([[350.0, 420.0], [650.0, 420.0], [650.0, 580.0], [350.0, 580.0]])
    for c in corners:  # every true corner has a reduced vertex within 25 m (the jitter is 4 m)
        assert np.min(np.linalg.norm(reduced - c, axis=1)) < 25.0


def regular_polygon(sides: int, across: float, centre: tuple[float, float], rotation: float) -> np.ndarray:
    angles = rotation + 2 * math.pi * np.arange(sides) / sides
    radius = across / 2.0
    outline: np.ndarray = np.array(centre) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return outline


@pytest.mark.parametrize("sides", [4, 6])
@pytest.mark.parametrize("across", [20.0, 80.0, 500.0])
@pytest.mark.parametrize("centre", [(260.0, 260.0), (500.0, 500.0), (740.0, 700.0)])
@pytest.mark.parametrize("rotation", [0.0, math.pi / 4, math.pi / 6])
def test_answer_regions_make_sense_anywhere_at_any_size(
    sides: int, across: float, centre: tuple[float, float], rotation: float
) -> None:
    poly = regular_polygon(sides, across, centre, rotation)
    sketch = make_sketch("Shape", poly, SketchConfig(vertices=sides), AREA)
    model = sketch.relations
    c = np.array(centre)
    assert model.probability(INSIDE, c[None])[0] > 0.9
    assert model.probability(NEAR, c[None])[0] > 0.9
    far = 1.5 * across  # "well north": one and a half sketch widths from the centre
    for rel, offset in ((NORTH, (0, far)), (SOUTH, (0, -far)), (EAST, (far, 0)), (WEST, (-far, 0))):
        point = (c + np.array(offset))[None]
        assert model.probability(rel, point)[0] > 0.8, RELATIONS[rel]
        assert model.probability(INSIDE, point)[0] < 0.01


def test_softmax_classes_sum_to_one_everywhere() -> None:
    rng = np.random.default_rng(0)
    sketch = make_sketch("Blob", rng.uniform(300, 500, (30, 2)), CONFIG, AREA)
    pts = rng.uniform(-2000, 3000, (20000, 2))
    for model in (sketch.relations.classes, sketch.relations.near):
        probs = model.probabilities(pts)
        assert np.all(np.isfinite(probs))
        np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-12)
    compass = sum(sketch.relations.probability(r, pts) for r in (NORTH, SOUTH, EAST, WEST))
    np.testing.assert_allclose(compass + sketch.relations.probability(INSIDE, pts), 1.0, atol=1e-12)


@pytest.mark.parametrize(
    "base",
    [
        [[0.0, 0.0], [1.0, 0.1], [0.9, 0.8], [0.1, 1.0]],
        [[0.0, 0.0], [0.06, 0.0], [0.07, 1.0], [0.0, 0.98]],  # thin: its frame scale is its width
    ],
)
def test_model_is_invariant_to_translation_and_scale(base: list[list[float]]) -> None:
    a = make_sketch("A", 100 + 50 * np.array(base), SketchConfig(min_area_m2=1.0), AREA).relations
    b = make_sketch("B", 400 + 400 * np.array(base), CONFIG, AREA).relations
    unit = np.random.default_rng(1).uniform(-2, 3, (500, 2))
    for rel in range(len(RELATIONS)):
        np.testing.assert_allclose(a.probability(rel, 100 + 50 * unit), b.probability(rel, 400 + 400 * unit), atol=1e-9)


THIN, SQUARE, LARGE = "thin", "square", "large"
LABELLED_SHAPES = {
    THIN: [[100.0, 200.0], [124.0, 200.0], [124.0, 900.0], [100.0, 900.0]],  # a river: 24 m x 700 m
    SQUARE: [[400.0, 400.0], [500.0, 400.0], [500.0, 500.0], [400.0, 500.0]],
    LARGE: [[100.0, 100.0], [900.0, 100.0], [900.0, 900.0], [100.0, 900.0]],
}
HAND_LABELLED = [
    # (shape, point, relations a person calls true, relations a person calls false)
    (THIN, (112, 550), {INSIDE, NEAR}, {NORTH, SOUTH, EAST, WEST}),  # on the centreline
    (THIN, (112, 250), {INSIDE, NEAR}, {NORTH, SOUTH, EAST, WEST}),
    (THIN, (242, 550), {EAST}, {INSIDE, NORTH, SOUTH, WEST}),  # 118 m east, level with the middle
    (THIN, (242, 850), {EAST}, {INSIDE, NORTH, SOUTH, WEST}),  # level with the northern end
    (THIN, (242, 230), {EAST}, {INSIDE, NORTH, SOUTH, WEST}),
    (THIN, (-30, 700), {WEST}, {INSIDE, NORTH, SOUTH, EAST}),
    (THIN, (112, 1000), {NORTH}, {INSIDE, SOUTH, EAST, WEST}),  # beyond the northern end
    (THIN, (112, 80), {SOUTH}, {INSIDE, NORTH, EAST, WEST}),
    (THIN, (150, 500), {EAST, NEAR}, {INSIDE, NORTH, SOUTH, WEST}),  # just across the bank
    (THIN, (700, 550), {EAST}, {INSIDE, NEAR, NORTH, SOUTH, WEST}),  # far east
    (SQUARE, (450, 450), {INSIDE, NEAR}, {NORTH, SOUTH, EAST, WEST}),
    (SQUARE, (540, 450), {EAST, NEAR}, {INSIDE, NORTH, SOUTH, WEST}),
    (SQUARE, (450, 540), {NORTH, NEAR}, {INSIDE, SOUTH, EAST, WEST}),
    (SQUARE, (360, 470), {WEST, NEAR}, {INSIDE, NORTH, SOUTH, EAST}),
    (SQUARE, (430, 360), {SOUTH, NEAR}, {INSIDE, NORTH, EAST, WEST}),
    (SQUARE, (600, 490), {EAST}, {INSIDE, NEAR, NORTH, SOUTH, WEST}),  # level with the north-east corner
    (SQUARE, (900, 450), {EAST}, {INSIDE, NEAR, NORTH, SOUTH, WEST}),
    (LARGE, (500, 500), {INSIDE, NEAR}, {NORTH, SOUTH, EAST, WEST}),
    (LARGE, (420, 580), {INSIDE, NEAR}, {NORTH, SOUTH, EAST, WEST}),
    (LARGE, (500, 1150), {NORTH, NEAR}, {INSIDE, SOUTH, EAST, WEST}),  # 250 m beyond its northern edge
    (LARGE, (1150, 300), {EAST, NEAR}, {INSIDE, NORTH, SOUTH, WEST}),
]
TRUE_AT_LEAST, FALSE_AT_MOST = 0.7, 0.1
"""A relation a person calls true has p >= 0.7 and one called false p <= 0.1 (the model is
soft within about a tenth of the frame scale of an edge; the labelled points lie beyond that)."""


@pytest.mark.parametrize(("shape", "point", "true", "false"), HAND_LABELLED)
def test_relations_mean_what_a_person_means_on_thin_square_and_large_sketches(
    shape: str, point: tuple[float, float], true: set[int], false: set[int]
) -> None:
    model = make_sketch("Landmark", LABELLED_SHAPES[shape], CONFIG, AREA).relations
    p = np.array([model.probability(rel, np.array([point], dtype=float))[0] for rel in range(len(RELATIONS))])
    for rel in true:
        assert p[rel] >= TRUE_AT_LEAST, f"{RELATIONS[rel]} at {point} of the {shape} sketch: {p[rel]:.3f}"
    for rel in false:
        assert p[rel] <= FALSE_AT_MOST, f"{RELATIONS[rel]} at {point} of the {shape} sketch: {p[rel]:.3f}"


def test_a_thin_sketch_is_as_sharp_across_as_a_square() -> None:
    """The frame scale is the width across for a thin sketch, the root of the area for a square."""
    river = make_sketch("River", LABELLED_SHAPES[THIN], CONFIG, AREA).relations
    square = make_sketch("Square", LABELLED_SHAPES[SQUARE], CONFIG, AREA).relations
    assert river.classes.scale == pytest.approx(24.0)
    assert square.classes.scale == pytest.approx(100.0)
    centreline = river.probability(INSIDE, np.array([[112.0, 550.0]]))[0]
    middle = square.probability(INSIDE, np.array([[450.0, 450.0]]))[0]
    assert centreline > middle - 0.02  # two long edges compete with the interior, not four
    # Near reaches half the root of the area beyond the river (0.5 * 130 m), not half its width
    assert river.probability(NEAR, np.array([[124.0 + 50.0, 550.0]]))[0] > 0.9
    assert river.probability(NEAR, np.array([[124.0 + 90.0, 550.0]]))[0] < 0.05


@pytest.mark.parametrize(
    ("polygon", "width"),
    [
        ([[0, 0], [10, 0], [10, 3], [0, 3]], 3.0),
        ([[0, 0], [4, 0], [0, 3]], 2.4),  # the right triangle's height over its hypotenuse
        ([[0, 0], [2, 0], [3, 1], [2, 2], [0, 2], [-1, 1]], 2.0),
    ],
)
def test_minimum_width_of_convex_polygons(polygon: list[list[float]], width: float) -> None:
    assert minimum_width(np.array(polygon, dtype=float)) == pytest.approx(width)


def test_distances_to_a_polygon_are_zero_inside_and_to_the_nearest_edge_outside() -> None:
    """Non-convex too (an L), and a polygon with a repeated vertex gives distances, not NaN."""
    ell = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 40.0], [40.0, 40.0], [40.0, 100.0], [0.0, 100.0]])
    points = np.array([[20.0, 20.0], [70.0, 70.0], [130.0, 0.0], [-30.0, -40.0], [20.0, 150.0]])
    np.testing.assert_allclose(distances_to_polygon(points, ell), [0.0, 30.0, 30.0, 50.0, 50.0])
    repeated = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    np.testing.assert_allclose(distances_to_polygon(np.array([[13.0, 4.0], [5.0, 5.0]]), repeated), [3.0, 0.0])
    assert distance_to_polygon(130.0, 0.0, ell) == pytest.approx(30.0)


def test_the_closing_vertex_is_never_repeated() -> None:
    square = np.array([[100.0, 100.0], [200.0, 100.0], [200.0, 200.0], [100.0, 200.0], [100.0, 100.0]])
    sketch = make_sketch("Closed", square, CONFIG, AREA)
    assert len(sketch.vertices) == 4
    assert sketch.relations.classes.n_classes == 5
    assert signed_area(sketch.vertices) == pytest.approx(10000.0)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([[100, 100], [200, 200]], "at least 3 distinct points"),
        ([[100, 100], [100, 100], [100, 100], [200, 200]], "at least 3 distinct points"),
        ([[100, 100], [200, 200], [300, 300], [400, 400]], "one line"),
        ([[100, 100], [1200, 100], [100, 300]], "outside the map"),
        ([[100, 100], [102, 100], [100, 102]], "draw around the whole landmark"),
    ],
)
def test_degenerate_sketches_are_refused_with_what_to_do(points: list[list[float]], message: str) -> None:
    with pytest.raises(SketchError, match=message):
        make_sketch("Bad", np.array(points, dtype=float), CONFIG, AREA)


REFERENCE_SKETCHES = {
    # label: outline; thin (a river), square, large and off-centre, and a triangle
    "River": [[100.0, 200.0], [124.0, 200.0], [124.0, 900.0], [100.0, 900.0]],
    "Square": [[400.0, 400.0], [500.0, 400.0], [500.0, 500.0], [400.0, 500.0]],
    "Valley": [[50.0, 50.0], [950.0, 80.0], [900.0, 950.0], [80.0, 900.0]],
    "Shed": [[700.0, 100.0], [760.0, 110.0], [720.0, 170.0]],
}


def test_compiled_relation_kernels_match_the_numpy_reference() -> None:
    """The kernels the planner and the filter run (one point, and every particle) against
    ``RelationModel.probability`` on random points in and around each sketch, every relation."""
    codebook = Codebook()
    for label, outline in REFERENCE_SKETCHES.items():
        codebook = codebook.add(make_sketch(label, outline, CONFIG, AREA))
    sp = codebook.semantic_params()
    rng = np.random.default_rng(11)
    states = np.zeros((4000, STATE_DIM))
    states[:, TARGET_X] = rng.uniform(-200.0, 1200.0, len(states))
    states[:, TARGET_Y] = rng.uniform(-200.0, 1200.0, len(states))
    states[:, MODE] = rng.integers(0, 3, len(states))
    points = np.ascontiguousarray(states[:, [TARGET_X, TARGET_Y]])
    compiled = np.empty(len(states))
    for q, question in enumerate(codebook.questions()):
        if question.label is None:  # the mode question: an indicator of road mode
            expected = (states[:, MODE] == ROAD).astype(float)
        else:
            sketch = codebook.find(question.label)
            assert sketch is not None
            expected = sketch.relations.probability(RELATIONS.index(question.relation), points)
        relation_truths(sp, q, states, compiled)
        np.testing.assert_allclose(compiled, expected, rtol=1e-12, atol=1e-15, err_msg=question.render())
        for i in range(0, len(states), 97):
            one = relation_truth(sp, q, states[i, TARGET_X], states[i, TARGET_Y], states[i, MODE])
            assert one == pytest.approx(expected[i], rel=1e-12, abs=1e-15)
