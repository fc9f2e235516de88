"""The simulated operator's statistics: intervals, accuracy, availability, sketches of true landmarks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harps.core.domain.codebook import Codebook, make_sketch, reference_outline
from harps.core.domain.geometry import centroid, convex_hull, signed_area
from harps.core.domain.scenario import load_scenario
from harps.core.domain.sensors import NO, NULL, YES
from harps.core.errors import SettingError
from harps.core.sim.human import SimulatedHuman, SimulatedHumanConfig, sketch_points


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("default")


def test_statements_come_at_exponential_intervals_with_the_configured_mean(scenario) -> None:
    human = SimulatedHuman(scenario, SimulatedHumanConfig(statement_interval_s=30.0), np.random.default_rng(11))
    times: list[float] = []
    t = 0.0
    while len(times) < 2000:
        t += 1.0
        if human.statement(t, Codebook(), (500.0, 500.0), True, lambda label: [0.0] * 6) is not None:
            times.append(t)
    gaps = np.diff([0.0, *times])
    # Polled once a second: the gaps are the exponential's, rounded up to whole seconds (about +0.5 s).
    assert gaps.mean() == pytest.approx(30.5, rel=0.05)
    assert np.std(gaps) == pytest.approx(30.0, rel=0.08)  # an exponential's sd equals its mean


def test_answers_follow_the_true_accuracy_and_availability(scenario) -> None:
    config = SimulatedHumanConfig(accuracy=0.8, availability=0.6, answer_latency_s=3.0)
    human = SimulatedHuman(scenario, config, np.random.default_rng(5))
    answers = [human.answer(1.0) for _ in range(20_000)]  # the relation certainly holds
    codes = np.array([a for a, _ in answers])
    n = len(codes)
    assert (codes == NULL).mean() == pytest.approx(0.4, abs=0.015)
    assert (codes == YES).mean() == pytest.approx(0.6 * 0.8, abs=0.015)
    assert (codes == NO).mean() == pytest.approx(0.6 * 0.2, abs=0.01)
    latencies = np.array([lat for a, lat in answers if a != NULL])
    assert latencies.mean() == pytest.approx(3.0, rel=0.05)
    assert n == 20_000
    assert all(lat == 0.0 for a, lat in answers if a == NULL)


def test_statements_are_correct_with_the_true_accuracy(scenario) -> None:
    human = SimulatedHuman(
        scenario,
        SimulatedHumanConfig(accuracy=0.7, statement_interval_s=1.0, mode_statement_probability=1.0),
        np.random.default_rng(2),
    )
    heard = [human.statement(float(t), Codebook(), (0.0, 0.0), True, lambda label: [0.0] * 6) for t in range(1, 20_001)]
    said = [s for s in heard if s is not None]
    assert len(said) > 5000
    assert all(s.relation == "road" for s in said)
    assert np.mean([s.holds for s in said]) == pytest.approx(0.7, abs=0.02)  # the target is on a road


def test_a_statement_is_about_the_nearest_sketch_and_its_most_true_relation(scenario) -> None:
    cb = Codebook()
    for label in ("Pond", "Lake"):
        cb = cb.add(make_sketch(label, scenario.region(label).polygon, scenario.sketch, scenario.area))
    human = SimulatedHuman(
        scenario,
        SimulatedHumanConfig(
            accuracy=1.0, statement_interval_s=1.0, mode_statement_probability=0.0, hedge_probability=0.0
        ),
        np.random.default_rng(3),
    )
    truths = {"Pond": [0.0, 0.1, 0.0, 0.9, 0.0, 0.0], "Lake": [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]}
    said = None
    t = 0.0
    while said is None:
        t += 1.0
        said = human.statement(t, cb, (930.0, 600.0), False, lambda label: truths[label])
    assert (said.relation, said.label, said.negated, said.hedged) == ("south", "Pond", False, False)


def test_the_operator_names_the_landmark_whose_outline_is_nearest(scenario) -> None:
    """By the end of a long river the operator speaks of the river, though a field's centre is nearer
    (136 m against the river's 440 m)."""
    river = np.array([[500.0, 0.0], [524.0, 0.0], [524.0, 1000.0], [500.0, 1000.0]])
    field = np.array([[560.0, 0.0], [760.0, 0.0], [760.0, 200.0], [560.0, 200.0]])
    cb = Codebook().add(make_sketch("River", river, scenario.sketch, scenario.area))
    cb = cb.add(make_sketch("Field", field, scenario.sketch, scenario.area))
    config = SimulatedHumanConfig(accuracy=1.0, statement_interval_s=1.0, mode_statement_probability=0.0)
    human = SimulatedHuman(scenario, config, np.random.default_rng(3))
    said = None
    t = 0.0
    while said is None:
        t += 1.0
        said = human.statement(t, cb, (530.0, 60.0), False, lambda label: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    assert (said.relation, said.label) == ("near", "River")


def test_without_a_landmark_the_operator_speaks_of_the_targets_mode(scenario) -> None:
    """A camera's view in the codebook is a reference, not a landmark to describe the target by."""
    outline = reference_outline("cam 1", scenario.area, scenario.cameras)
    assert outline is not None
    cb = Codebook().add(make_sketch("cam 1", outline[0], scenario.sketch, scenario.area))
    human = SimulatedHuman(scenario, SimulatedHumanConfig(statement_interval_s=1.0), np.random.default_rng(5))
    said = [human.statement(float(t), cb, (700.0, 600.0), True, lambda label: [1.0] * 6) for t in range(1, 200)]
    assert {s.relation for s in said if s is not None} == {"road"}


def test_sketches_surround_the_true_landmark_with_poisson_plus_3_points(scenario) -> None:
    rng = np.random.default_rng(8)
    lake = scenario.region("Lake")
    true_centre = centroid(convex_hull(np.asarray(lake.polygon, dtype=float)))
    true_size = math.sqrt(signed_area(convex_hull(np.asarray(lake.polygon, dtype=float))))
    counts, offsets, sizes = [], [], []
    for _ in range(500):
        pts = sketch_points(lake, 3.0, 8.0, 0.12, scenario.area.width, scenario.area.height, rng)
        counts.append(len(pts))
        assert np.all((pts >= 0) & (pts <= 1000))
        sketch = make_sketch("Lake", pts, scenario.sketch, scenario.area)
        offsets.append(np.hypot(*(centroid(sketch.vertices) - true_centre)))
        sizes.append(math.sqrt(sketch.area))
    assert min(counts) >= 3
    assert np.mean(counts) == pytest.approx(6.0, abs=0.2)
    assert np.median(offsets) < 0.25 * true_size  # centred on the landmark
    assert 0.5 * true_size < np.median(sizes) < 1.1 * true_size  # about its size (a hull of few points is smaller)


def test_sketches_arrive_at_the_configured_mean_interval_and_tag_terrain(scenario) -> None:
    gaps = []
    factors = {}
    for seed in range(60):
        human = SimulatedHuman(scenario, SimulatedHumanConfig(sketch_interval_s=20.0), np.random.default_rng(seed))
        cb, last = Codebook(), 0.0
        for t in range(1, 3000):
            sketch = human.sketch(float(t), cb)
            if sketch is not None:
                gaps.append(t - last)
                last = t
                cb = cb.add(sketch)
                factors[sketch.label] = sketch.speed_factor
        assert len(cb.sketches) <= len(scenario.regions)
    assert np.mean(gaps) == pytest.approx(20.5, rel=0.06)
    assert factors["Pond"] == 0.0
    assert factors["Woods"] == 0.5
    assert factors["Town"] is None


def test_no_sketch_interval_means_no_sketches(scenario) -> None:
    human = SimulatedHuman(scenario, SimulatedHumanConfig(sketch_interval_s=None), np.random.default_rng(0))
    assert all(human.sketch(float(t), Codebook()) is None for t in range(1000))


@pytest.mark.parametrize(
    ("field", "value"),
    [("accuracy", 1.2), ("availability", -0.1), ("sketch_interval_s", 0.0), ("answer_latency_s", -1.0)],
)
def test_bad_settings_are_refused(field, value) -> None:
    with pytest.raises(SettingError, match=field):
        SimulatedHumanConfig(**{field: value})


def test_max_sketches_and_extra_areas_give_exactly_that_many_sketches(scenario) -> None:
    for count in (1, 14):
        config = SimulatedHumanConfig(sketch_interval_s=5.0, max_sketches=count, extra_areas=True)
        human = SimulatedHuman(scenario, config, np.random.default_rng(count))
        cb = Codebook()
        for t in range(1, 2000):
            sketch = human.sketch(float(t), cb)
            if sketch is not None:
                cb = cb.add(sketch)
        assert len(cb.sketches) == count
        areas = [s for s in cb.labels if s.startswith("Area ")]
        assert len(areas) == max(0, count - len(scenario.regions))
