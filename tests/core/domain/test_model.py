"""The HARPS POMDP, its filter and question selection: consistency, concentration, robustness."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from harps.core.domain.codebook import Codebook, Question, make_sketch
from harps.core.domain.dynamics import DRONE_NODE, MODE, TARGET_X, TARGET_Y, TIME
from harps.core.domain.geometry import centroid, points_in_polygon
from harps.core.domain.model import (
    HarpsModel,
    observation,
    split_observation,
    toward_target_rollout,
)
from harps.core.domain.scenario import load_scenario
from harps.core.domain.sensors import NO, NULL, YES, ZONE_CAPTURED, HumanSensor
from harps.core.domain.target_filter import TargetFilter, reference_likelihoods
from harps.core.errors import SettingError
from harps.core.planning.questions import information_gains, select_questions
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.generative import Step
from harps.core.pomdp.pomcp import POMCP, PlannerConfig
from harps.core.sim.world import World, WorldStreams

SC = load_scenario("default")


@pytest.fixture(scope="module")
def codebook() -> Codebook:
    cb = Codebook()
    for label in ("Pond", "Town", "Lake"):
        cb = cb.add(make_sketch(label, np.asarray(SC.region(label).polygon), SC.sketch, SC.area))
    return cb


def test_action_layout_and_legal_mask(codebook: Codebook) -> None:
    m = HarpsModel(SC, codebook, offered=(0, 4))
    assert m.slots == 1 + SC.questions.top_k
    assert m.n_actions == m.moves.shape[1] * m.slots
    s = m.sample_initial(1, np.random.default_rng(0))[0]
    legal = m.legal_actions(s)
    node = int(s[DRONE_NODE])
    n_moves = int((m.moves[node] >= 0).sum())
    assert len(legal) == n_moves * 3  # no question, and the two offered ones
    assert all(a % m.slots in (0, 1, 2) for a in legal)
    assert m.parts(m.action(0, 2), node).question == m.questions[4]
    robot = HarpsModel(SC, codebook, questions_enabled=False)
    assert robot.slots == 1
    assert len(robot.legal_actions(s)) == n_moves


def test_observation_likelihood_matches_the_generative_step(codebook: Codebook) -> None:
    """P(o) estimated from gen's draws agrees with the mean of obs_prob over the successors."""
    m = HarpsModel(SC, codebook, offered=(codebook.question_id(Question("north", "Lake")),))
    rng = np.random.default_rng(4)
    s = m.sample_initial(1, rng)[0]
    s[TARGET_X], s[TARGET_Y] = 560.0, 540.0  # near the drone's first moves, so readings vary
    action = m.action(0, 1)
    n = 20_000
    pred = m.predict(np.repeat(s[None], n, axis=0), action, rng)
    nonterminal = ~pred.terminal
    for o in range(9):
        freq = float(np.mean(pred.observations[nonterminal] == o))
        lik = m.likelihood(np.repeat(s[None], int(nonterminal.sum()), axis=0), action, pred.next_states[nonterminal], o)
        # both estimate P(o | s, a); s.e. below 0.004 at n = 20000: tolerance 0.015
        assert freq == pytest.approx(float(lik.mean()), abs=0.015), split_observation(o)


def test_no_question_means_a_null_answer_and_no_cost(codebook: Codebook) -> None:
    m = HarpsModel(SC, codebook, offered=(0,))
    rng = np.random.default_rng(1)
    s = m.sample_initial(1, rng)[0]

    def cost(step: Step) -> float:
        """A step's reward less the capture reward it holds if its flight ended in a capture (the
        scenario's, discounted over the flight): what the action's question part cost."""
        if split_observation(step.observation)[0] != ZONE_CAPTURED:
            return step.reward
        question_cost: float = step.reward - SC.reward.capture * SC.reward.discount_per_s**step.duration
        return question_cost

    step = m.step(s, m.action(0, 0), rng)
    assert split_observation(step.observation)[1] == NULL
    assert cost(step) == pytest.approx(0.0, abs=1e-9)
    asked = m.step(s, m.action(0, 1), rng)
    assert cost(asked) == pytest.approx(-1.0)
    assert asked.next_state[TIME] == pytest.approx(asked.duration)


def test_belief_concentrates_inside_after_consistent_answers(codebook: Codebook) -> None:
    m = HarpsModel(SC, codebook, start_node=20)  # the drone starts on the middle bridge
    rng = np.random.default_rng(2)
    belief = ParticleBelief.from_model(m, 10_000, rng)
    tracker = TargetFilter()
    sketch = codebook.find("Town")
    assert sketch is not None
    town = sketch.vertices
    inside_q = codebook.question_id(Question("inside", "Town"))

    def p_inside(b: ParticleBelief) -> float:
        return b.probability(points_in_polygon(np.ascontiguousarray(b.states[:, [TARGET_X, TARGET_Y]]), town))

    before = p_inside(belief)
    for _ in range(5):
        belief, report = tracker.fuse_answer(m, belief, inside_q, YES, rng)
        assert np.isfinite(report.ess)
    after = p_inside(belief)
    # the prior puts about a quarter of the road length in town; five yeses at 0.9 accuracy
    assert before < 0.4
    assert after > 0.95


def test_contradictions_never_give_nan_or_an_empty_belief(codebook: Codebook) -> None:
    # the scenario refuses an assumed accuracy of 1 (see the validation tests); the model must still survive it
    certain = dataclasses.replace(SC, human=dataclasses.replace(SC.human, assumed_accuracy=1.0))
    m = HarpsModel(certain, codebook)
    rng = np.random.default_rng(3)
    belief = ParticleBelief.from_model(m, 2000, rng)
    tracker = TargetFilter()
    inside = codebook.question_id(Question("inside", "Pond"))
    road = codebook.question_id(Question("road"))
    reports = []
    for k in range(40):  # "on the road", "off the road", ... credited as certain: each one kills every particle
        belief, report = tracker.fuse_statement(m, belief, road, k % 2 == 0, False, rng)
        reports.append(report)
        belief, report = tracker.fuse_answer(m, belief, inside, YES if k % 3 else NO, rng)
        reports.append(report)
        assert belief.n == 2000
        assert np.all(np.isfinite(belief.weights))
        assert np.all(np.isfinite(belief.states))
        assert belief.weights.sum() == pytest.approx(1.0)
    assert any(r.depleted for r in reports)
    assert all(r.reinvigorated > 0 or r.observation_discarded for r in reports if r.depleted)


def test_a_detection_pulls_the_belief_to_the_cone() -> None:
    m = HarpsModel(SC)
    rng = np.random.default_rng(5)
    belief = ParticleBelief.from_model(m, 5000, rng)
    tracker = TargetFilter()
    x, y = SC.roads.nodes[16]  # the west end of the through road, looking east along it
    d = np.hypot(belief.states[:, TARGET_X] - x, belief.states[:, TARGET_Y] - y)
    prior = belief.probability(d < 150.0)
    assert prior < 0.15  # mass within 150 m, most of it behind or beside the drone
    belief, _ = tracker.observe_second(m, belief, 1.0, 1.0, (x, y, 1.0, 0.0), 1, rng)  # Detected
    d = np.hypot(belief.states[:, TARGET_X] - x, belief.states[:, TARGET_Y] - y)
    assert belief.probability(d < 150.0) > 0.5 > 3 * prior


def test_information_gain_prefers_informative_questions(codebook: Codebook) -> None:
    m = HarpsModel(SC, codebook)
    rng = np.random.default_rng(6)
    states = m.sample_initial(4000, rng)
    states[:2000, MODE] = 1.0  # half the particles walking: the mode question is worth a full bit of doubt
    belief = ParticleBelief.uniform(states)
    gains = information_gains(m, belief)
    assert gains.shape == (len(m.questions),)
    assert np.all(gains >= 0)
    road = codebook.question_id(Question("road"))
    pond_inside = codebook.question_id(Question("inside", "Pond"))  # no road runs through the pond
    assert gains[road] > 0.2
    assert gains[pond_inside] < 0.01
    chosen = select_questions(m, belief)
    assert len(chosen) == SC.questions.top_k
    assert list(chosen) == sorted(chosen)
    assert road in chosen
    assert select_questions(m, belief) == chosen  # deterministic


def test_world_and_planner_play_a_trial(codebook: Codebook) -> None:
    rngs = [np.random.default_rng(k) for k in range(3)]
    world = World(SC, WorldStreams(*(np.random.default_rng([0, k]) for k in range(4))))
    m = HarpsModel(SC, codebook, start_node=world.start_node)
    belief = ParticleBelief.from_model(m, 2000, rngs[1])
    tracker = TargetFilter()
    planner = POMCP(m, PlannerConfig(simulations=200, exploration=100.0, max_depth=10))
    for _ in range(5):
        action, info = planner.plan(belief, rngs[2])
        parts = m.parts(action, world.drone_node)
        flight = world.fly_to(parts.destination)
        assert flight.elapsed > 0
        assert len(flight.readings) == len(flight.record)
        if flight.captured or flight.timed_out:
            break
        belief, reports = tracker.observe_flight(m, belief, flight.observation, rngs[1])
        assert len(reports) == len(flight.readings)
        assert np.all(belief.states[:, DRONE_NODE] == world.drone_node)
        assert belief.states[0, TIME] == pytest.approx(world.time)
        planner.advance(action, observation(int(flight.readings.max()), NULL))


def test_sketch_metadata_changes_only_the_robots_model() -> None:
    lake = np.asarray(SC.region("Lake").polygon)
    cb = Codebook().add(make_sketch("Lake", lake, SC.sketch, SC.area, speed_factor=0.0))
    m = HarpsModel(SC, cb)
    assert m.speed_factor_at(300, 390) == 0.0
    assert HarpsModel(SC).speed_factor_at(300, 390) == 1.0
    m2 = m.with_offered((0,))
    assert m2.version == m.version + 1
    assert m2.codebook is m.codebook


def test_the_greedy_rollout_flies_at_the_simulated_target_three_times_in_four() -> None:
    model = HarpsModel(load_scenario("default"))
    state = model.sample_initial(1, np.random.default_rng(0))[0]
    node = int(state[DRONE_NODE])
    moves = model.moves[node][model.moves[node] >= 0]
    target = model.scenario.roads.nodes[int(moves[-1])]  # put the target on the last move's destination
    state[TARGET_X], state[TARGET_Y] = target
    rng = np.random.default_rng(1)
    picks = np.array(
        [toward_target_rollout(model.params, state, np.ones(model.n_actions, dtype=np.bool_), rng) for _ in range(4000)]
    )
    assert np.all(picks % model.slots == 0)  # rollouts never ask
    share = np.mean(picks // model.slots == len(moves) - 1)
    assert share == pytest.approx(0.75 + 0.25 / len(moves), abs=0.02)


def test_the_reference_likelihood_is_a_choice_among_the_sketches() -> None:
    """Over the K sketches the named one's probabilities sum to 1 at every particle; the nearest
    sketch is the likeliest named; ``any_share`` 1 makes every sketch alike (nothing is read from
    the choice), and far from every sketch the choice is decided by the distance differences."""
    distances = np.array([[0.0, 300.0, 600.0], [290.0, 10.0, 700.0], [550.0, 700.0, 5.0], [7000.0, 6900.0, 6800.0]])
    distances = np.vstack([distances, [150.0, 150.0, 600.0]])
    each = np.stack([reference_likelihoods(distances, k, 50.0, 0.2) for k in range(3)], axis=1)
    np.testing.assert_allclose(each.sum(axis=1), 1.0)
    assert list(np.argmax(each[:3], axis=1)) == [0, 1, 2]
    assert each[0, 0] == pytest.approx(0.2 / 3 + 0.8 / (1 + np.exp(-6.0) + np.exp(-12.0)))
    np.testing.assert_allclose(each[4, :2], 0.2 / 3 + 0.8 * 0.5, rtol=1e-3)  # halfway between two
    assert np.all(np.isfinite(each[3]))
    assert each[3].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(reference_likelihoods(distances, 1, 50.0, 1.0), 1.0 / 3)


def test_the_nearest_landmark_is_judged_by_its_outline_not_its_centre() -> None:
    """A point by the end of a long, thin landmark is nearest that landmark, though the centre of a
    compact one beside it is nearer; a point inside a landmark is at distance 0 from it."""
    river = np.array([[500.0, 0.0], [524.0, 0.0], [524.0, 1000.0], [500.0, 1000.0]])
    field = np.array([[560.0, 0.0], [760.0, 0.0], [760.0, 200.0], [560.0, 200.0]])
    cb = Codebook()
    for label, outline in (("River", river), ("Field", field)):
        cb = cb.add(make_sketch(label, outline, SC.sketch, SC.area))
    distances = cb.landmark_distances(np.array([[530.0, 60.0], [512.0, 500.0], [700.0, 100.0]]))
    np.testing.assert_allclose(distances[0], [6.0, 30.0], atol=1e-6)
    assert distances[1, 0] == 0.0
    assert distances[2, 1] == 0.0
    near_end = cb.nearest(530.0, 60.0)  # the Field's centre (660, 100) is 136 m away, the River's (512, 500) 440 m
    assert near_end is not None
    assert near_end.label == "River"
    states = np.zeros((2, 15))
    states[:, TARGET_X], states[:, TARGET_Y] = [530.0, 530.0], [60.0, 500.0]
    named = reference_likelihoods(cb.landmark_distances(states[:, [TARGET_X, TARGET_Y]]), 0, 50.0, 0.2)
    assert named[0] > 0.55
    assert named[1] > 0.85


def test_a_statement_reads_which_sketch_it_names_and_a_denial_does_not(codebook: Codebook) -> None:
    """ "North of the Lake" moves more of the belief near the Lake than the relation alone does (the
    operator talks about the sketch nearest the target: the Lake rather than the Pond or the Town);
    "not north of the Lake" is read by its relation alone, and the settings' off switch
    (``reference_any`` 1) reads every statement so."""
    rng = np.random.default_rng(5)
    prior = ParticleBelief.from_model(HarpsModel(SC, codebook), 4000, rng)
    off = dataclasses.replace(SC, human=dataclasses.replace(SC.human, reference_any=1.0))
    question = codebook.question_id(Question("north", "Lake"))
    lake = centroid(codebook.sketches[codebook.labels.index("Lake")].vertices)

    def fused(scenario: object, holds: bool) -> ParticleBelief:
        model = HarpsModel(scenario, codebook)  # type: ignore[arg-type]
        belief, _report = TargetFilter().fuse_statement(model, prior, question, holds, False, np.random.default_rng(9))
        return belief

    def near_lake(belief: ParticleBelief) -> float:
        d = np.hypot(belief.states[:, TARGET_X] - lake[0], belief.states[:, TARGET_Y] - lake[1])
        return float(belief.weights[d < 250.0].sum())

    assert near_lake(fused(SC, True)) > near_lake(fused(off, True)) + 0.1
    denied, denied_off = fused(SC, False), fused(off, False)
    np.testing.assert_array_equal(denied.weights, denied_off.weights)
    np.testing.assert_array_equal(denied.states, denied_off.states)


def test_camera_views_and_points_are_references_not_landmarks(codebook: Codebook) -> None:
    """A camera's view and a point's disc join the codebook as sketches, but an operator picks them
    by what a camera shows or by coordinates: they are not landmarks, the nearest landmark ignores
    them, and a statement about one is read by its relation alone."""
    from harps.core.domain.codebook import reference_outline

    cb = codebook
    for label in ("cam 2", "300,300"):
        outline = reference_outline(label, SC.area, SC.cameras)
        assert outline is not None
        cb = cb.add(make_sketch(label, outline[0], SC.sketch, SC.area))
    assert [cb.labels[i] for i in cb.landmarks()] == ["Pond", "Town", "Lake"]
    assert cb.landmark_distances(np.zeros((4, 2))).shape == (4, 3)
    nearest = cb.nearest(300.0, 300.0)
    assert nearest is not None
    assert nearest.label == "Lake"
    assert Codebook().nearest(1.0, 1.0) is None
    rng = np.random.default_rng(2)
    prior = ParticleBelief.from_model(HarpsModel(SC, cb), 2000, rng)
    off = dataclasses.replace(SC, human=dataclasses.replace(SC.human, reference_any=1.0))
    for label in ("cam 2", "300,300"):
        question = cb.question_id(Question("inside", label))
        read = [
            TargetFilter().fuse_statement(HarpsModel(s, cb), prior, question, True, False, np.random.default_rng(4))[0]
            for s in (SC, off)
        ]
        np.testing.assert_array_equal(read[0].weights, read[1].weights)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"reference_any": 1.5}, "reference_any must lie in [0.01, 1]"),
        ({"reference_any": 0.0}, "reference_any must lie in [0.01, 1]"),
        ({"reference_scale_m": 0.5}, "reference_scale_m must be at least 1 m"),
        ({"reference_scale_m": float("nan")}, "reference_scale_m must be at least 1 m"),
    ],
)
def test_a_human_sensor_refuses_a_reading_of_statements_it_cannot_use(changes: dict[str, float], message: str) -> None:
    with pytest.raises(SettingError, match=re.escape(message)):
        HumanSensor(**changes)
    assert HumanSensor.assumed(SC.human).reference_scale_m == SC.human.reference_scale_m == 50.0


def test_withheld_questions_are_never_offered_and_none_withheld_changes_nothing(codebook: Codebook) -> None:
    m = HarpsModel(SC, codebook)
    states = m.sample_initial(4000, np.random.default_rng(6))
    states[:2000, MODE] = 1.0  # the mode question is among the best
    belief = ParticleBelief.uniform(states)
    chosen = select_questions(m, belief)
    road = codebook.question_id(Question("road"))
    assert road in chosen
    assert select_questions(m, belief, withheld=()) == chosen
    without = select_questions(m, belief, withheld={road})
    assert road not in without
    assert len(without) == SC.questions.top_k
    assert set(chosen) - {road} <= set(without)  # the next best takes its slot, the rest stay
