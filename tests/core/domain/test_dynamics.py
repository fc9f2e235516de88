"""HARPS target dynamics, drone flights and the view-cone sensor, with numbers."""

from __future__ import annotations

import numpy as np
import pytest

from harps.core.domain.codebook import Codebook, make_sketch
from harps.core.domain.dynamics import (
    DRONE_NODE,
    DRONE_X,
    DRONE_Y,
    EDGE_FROM,
    EDGE_TO,
    FOOT,
    GOAL_X,
    GOAL_Y,
    MODE,
    ROAD,
    SPEED,
    TARGET_X,
    TARGET_Y,
    TIME,
    move_targets,
    speed_factor,
)
from harps.core.domain.flight import RECORD_COLUMNS, fly, no_path, sensor_params
from harps.core.domain.geometry import points_in_polygon
from harps.core.domain.model import HarpsModel
from harps.core.domain.scenario import SensorConfig, load_scenario
from harps.core.domain.sensors import (
    ZONE_CAPTURED,
    ZONE_DETECTED,
    ZONE_NONE,
    sample_reading,
    view_zone,
)
from harps.core.sim.world import true_motion_params


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("default")


def speeds_by_mode(model: HarpsModel, seconds: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Per-second displacement of 2000 targets, split by the mode they kept through that second."""
    states = model.sample_initial(2000, rng)
    road, foot = [], []
    nodes = model.motion.nodes
    for _ in range(seconds):
        before = states.copy()
        move_targets(model.motion, states, 1.0, rng)
        step = np.hypot(states[:, TARGET_X] - before[:, TARGET_X], states[:, TARGET_Y] - before[:, TARGET_Y])
        # Distance along the roads: straight within a road; through the intersection after one turn.
        same_road = before[:, EDGE_TO] == states[:, EDGE_TO]
        one_turn = ~same_road & (states[:, EDGE_FROM] == before[:, EDGE_TO])
        corner = nodes[before[:, EDGE_TO].astype(int)]
        via = np.hypot(*(corner - before[:, [TARGET_X, TARGET_Y]]).T) + np.hypot(
            *(states[:, [TARGET_X, TARGET_Y]] - corner).T
        )
        driven = np.where(same_road, step, via)
        on_road = (before[:, MODE] == ROAD) & (states[:, MODE] == ROAD) & (same_road | one_turn)
        stayed_foot = (before[:, MODE] == FOOT) & (states[:, MODE] == FOOT)
        road.append(driven[on_road])
        foot.append(step[stayed_foot])
    return np.concatenate(road), np.concatenate(foot)


def test_road_and_foot_speeds(scenario) -> None:
    # seed 7; 2000 targets x 120 s; speeds drawn every second from N(20, 5) and N(5, 1).
    # Over 100k+ seconds the s.e. is below 0.02 m/s; tolerances +-0.3 and +-0.1 m/s.
    model = HarpsModel(scenario)
    road, foot = speeds_by_mode(model, 120, np.random.default_rng(7))
    assert road.mean() == pytest.approx(20.0, abs=0.3)
    assert foot.mean() == pytest.approx(5.0, abs=0.1)
    assert len(foot) > 10_000  # enough targets left the road to measure


def test_leaving_the_road_happens_at_the_configured_rate(scenario) -> None:
    model = HarpsModel(scenario)
    rng = np.random.default_rng(11)
    states = model.sample_initial(20_000, rng)
    move_targets(model.motion, states, 1.0, rng)
    left = float(np.mean(states[:, MODE] != ROAD))
    # 0.01 per second; binomial s.e. 0.0007 at n = 20000: a 4-sigma band
    assert left == pytest.approx(scenario.target.leave_road_per_s, abs=0.003)


def test_impassable_sketch_keeps_walkers_out(scenario) -> None:
    pond = np.array(scenario.region("Lake").polygon)
    codebook = Codebook().add(make_sketch("Lake", pond, scenario.sketch, scenario.area, speed_factor=0.0))
    model = HarpsModel(scenario, codebook)
    rng = np.random.default_rng(5)
    hull = codebook.sketches[0].vertices
    # 2000 walkers just outside the lake's west shore, all heading for a goal across it
    states = model.sample_initial(2000, rng)
    states[:, MODE] = FOOT
    states[:, TARGET_X] = rng.uniform(190, 215, 2000)
    states[:, TARGET_Y] = rng.uniform(360, 420, 2000)
    states[:, GOAL_X] = 420.0
    states[:, GOAL_Y] = rng.uniform(360, 420, 2000)
    states[:, SPEED] = 5.0
    assert not points_in_polygon(states[:, [TARGET_X, TARGET_Y]].copy(), hull).any()
    for _ in range(200):
        move_targets(model.motion, states, 1.0, rng)
        assert not points_in_polygon(np.ascontiguousarray(states[:, [TARGET_X, TARGET_Y]]), hull).any()
    # and without the sketch the same walkers do cross (so the test can fail)
    free = HarpsModel(scenario)
    states2 = states.copy()
    states2[:, MODE] = FOOT
    states2[:, TARGET_X] = 200.0
    states2[:, GOAL_X] = 420.0
    move_targets(free.motion, states2, 20.0, rng)
    assert points_in_polygon(np.ascontiguousarray(states2[:, [TARGET_X, TARGET_Y]]), hull).any()


def test_a_target_on_a_bridge_stays_on_the_road_and_keeps_moving(scenario) -> None:
    # The middle bridge (nodes 19-20) crosses the river, where walking is impossible. A target
    # that stepped off there could never take a step: it must drive on instead. Every second
    # is a chance to leave the road (rate 1), so each of the 200 targets is tested 20 times.
    motion = true_motion_params(scenario)
    assert speed_factor(motion, 480.0, 520.0) == 0.0  # the point is on the bridge, over the river
    eager = motion._replace(leave_road_per_s=1.0)
    rng = np.random.default_rng(3)
    states = HarpsModel(scenario).sample_initial(200, rng)
    states[:, TARGET_X], states[:, TARGET_Y] = 480.0, 520.0
    states[:, MODE], states[:, EDGE_FROM], states[:, EDGE_TO] = ROAD, 19, 20
    for _ in range(20):
        on_bridge = np.array([speed_factor(motion, x, y) == 0.0 for x, y in states[:, [TARGET_X, TARGET_Y]]])
        before = states.copy()
        move_targets(eager, states, 1.0, rng)
        assert (states[on_bridge, MODE] == ROAD).all()
        moved = np.hypot(*(states[:, [TARGET_X, TARGET_Y]] - before[:, [TARGET_X, TARGET_Y]]).T)
        assert (moved[on_bridge] > 0.0).all()
    # and off the bridge the same targets do leave the road (so the test can fail)
    assert (states[:, MODE] != ROAD).mean() > 0.9


def test_a_walker_inside_an_impassable_region_walks_out(scenario) -> None:
    # A sketch can be drawn around particles already walking there: they walk out at foot speed
    # rather than stand still for ever (a walk from outside still never enters; test above).
    pond = np.array(scenario.region("Lake").polygon)
    codebook = Codebook().add(make_sketch("Lake", pond, scenario.sketch, scenario.area, speed_factor=0.0))
    model = HarpsModel(scenario, codebook)
    centre = np.asarray(codebook.sketches[0].vertices).mean(axis=0)
    assert speed_factor(model.motion, *centre) == 0.0
    states = model.sample_initial(100, np.random.default_rng(0))
    states[:, MODE] = FOOT
    states[:, TARGET_X], states[:, TARGET_Y] = centre
    states[:, GOAL_X], states[:, GOAL_Y] = centre[0], centre[1] + 300.0
    steady = model.motion._replace(foot_speed_sd=0.0, foot_speed_mean=4.0)
    move_targets(steady, states, 1.0, np.random.default_rng(1))
    np.testing.assert_allclose(states[:, TARGET_Y], centre[1] + 4.0)  # one second at the full 4 m/s


def test_slow_sketch_halves_walking_speed(scenario) -> None:
    woods = np.array(scenario.region("Woods").polygon)
    codebook = Codebook().add(make_sketch("Woods", woods, scenario.sketch, scenario.area, speed_factor=0.5))
    model = HarpsModel(scenario, codebook)
    states = model.sample_initial(100, np.random.default_rng(0))
    states[:, MODE] = FOOT
    states[:, TARGET_X], states[:, TARGET_Y] = 100.0, 400.0  # inside the woods
    states[:, GOAL_X], states[:, GOAL_Y] = 100.0, 460.0
    steady = model.motion._replace(foot_speed_sd=0.0, foot_speed_mean=4.0)
    move_targets(steady, states, 1.0, np.random.default_rng(1))
    np.testing.assert_allclose(states[:, TARGET_Y], 402.0)  # 4 m/s at half speed for one second
    free = HarpsModel(scenario).motion._replace(foot_speed_sd=0.0, foot_speed_mean=4.0)
    move_targets(free, states, 1.0, np.random.default_rng(1))
    np.testing.assert_allclose(states[:, TARGET_Y], 406.0)  # the same walk without the sketch


def test_sensor_zones_and_confusion() -> None:
    cos_half = np.cos(np.radians(15.0))
    assert view_zone(0, 0, 1, 0, 60, 0, cos_half, 75, 150) == ZONE_CAPTURED
    assert view_zone(0, 0, 1, 0, 100, 10, cos_half, 75, 150) == ZONE_DETECTED
    assert (
        view_zone(0, 0, 1, 0, 60, 20, cos_half, 75, 150) == ZONE_NONE
    )  # 18 degrees off the heading: outside the 30 degree cone
    assert view_zone(0, 0, 1, 0, -60, 0, cos_half, 75, 150) == ZONE_NONE  # behind
    assert view_zone(0, 0, 1, 0, 200, 0, cos_half, 75, 150) == ZONE_NONE  # too far
    rng = np.random.default_rng(2)
    for zone in (ZONE_NONE, ZONE_DETECTED, ZONE_CAPTURED):
        readings = np.array([sample_reading(zone, 0.98, rng) for _ in range(40_000)])
        counts = np.bincount(readings, minlength=3) / len(readings)
        # 98% correct, 1% each other zone; s.e. 0.0007 at n = 40000: 4-sigma band
        assert counts[zone] == pytest.approx(0.98, abs=0.003)
        for other in set(range(3)) - {zone}:
            assert counts[other] == pytest.approx(0.01, abs=0.002)


def test_capture_is_detected_mid_flight_and_the_target_moves_all_the_way(scenario) -> None:
    model = HarpsModel(scenario, start_node=20)  # (520, 520); node 19 is (420, 520), across the middle bridge
    sensor = sensor_params(SensorConfig(cone_deg=30, capture_m=75, detect_m=150, accuracy=0.98))
    s = model.sample_initial(1, np.random.default_rng(0))[0]
    # the target crawls west along the bridge road towards node 19, 90 m ahead; the drone flies to 19
    s[TARGET_X], s[TARGET_Y] = 430.0, 520.0
    s[MODE] = ROAD
    s[7], s[8] = 20, 19  # EDGE_FROM, EDGE_TO: heading west too, slowly
    crawl = model.motion._replace(leave_road_per_s=0.0, road_speed_mean=1.0, road_speed_sd=0.0)
    record = np.zeros((100, RECORD_COLUMNS))
    captured, timed_out, elapsed, steps = fly(
        crawl, sensor, 600.0, model.motion.nodes, s, 19, 15.0, np.random.default_rng(1), record, no_path(), 0.0, 0
    )
    assert captured
    assert not timed_out
    # the drone starts 90 m east of the target, flies west at 15 m/s, the target at 1 m/s:
    # inside 75 m after about (90 - 75) / 14 = 1.1 s, i.e. at the second sub-step
    assert steps == 2
    assert elapsed == pytest.approx(2.0)
    # A flight that misses: the target sits far north; the flight to node 19 takes 100 / 15 s
    s = model.sample_initial(1, np.random.default_rng(0))[0]
    s[TARGET_X], s[TARGET_Y] = scenario.roads.nodes[41]  # the mountain top, driving down to node 40 (148 m)
    s[MODE], s[7], s[8], s[SPEED] = ROAD, 41, 40, 20.0
    before = (s[TARGET_X], s[TARGET_Y])
    steady = model.motion._replace(leave_road_per_s=0.0, road_speed_sd=0.0)
    captured, timed_out, elapsed, steps = fly(
        steady, sensor, 600.0, model.motion.nodes, s, 19, 15.0, np.random.default_rng(1), record, no_path(), 0.0, 0
    )
    assert not captured
    assert not timed_out
    assert elapsed == pytest.approx(100.0 / 15.0)
    assert steps == 7  # six whole seconds and a partial one
    assert s[TIME] == pytest.approx(100.0 / 15.0)
    # the target drove for the whole flight, not one step: 20 m/s x 6.67 s down the mountain road
    assert np.hypot(s[TARGET_X] - before[0], s[TARGET_Y] - before[1]) == pytest.approx(20.0 * elapsed, rel=0.02)
    assert s[DRONE_NODE] == 19
    assert (s[DRONE_X], s[DRONE_Y]) == tuple(scenario.roads.nodes[19])


def test_flight_respects_the_flight_time(scenario) -> None:
    model = HarpsModel(scenario, start_node=20)
    s = model.sample_initial(1, np.random.default_rng(0))[0]
    s[TARGET_X], s[TARGET_Y], s[SPEED] = 900.0, 900.0, 0.5
    s[TIME] = 598.5
    captured, timed_out, elapsed, _ = fly(
        model.motion,
        model.sensor,
        600.0,
        model.motion.nodes,
        s,
        19,
        15.0,
        np.random.default_rng(1),
        np.zeros((0, RECORD_COLUMNS)),
        no_path(),
        0.0,
        0,
    )
    assert timed_out
    assert not captured
    assert elapsed == pytest.approx(1.5)
    assert s[TIME] == pytest.approx(600.0)
