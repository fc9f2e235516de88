"""Scenarios: the map (roads, terrain, cameras) and every model parameter, from TOML.

The embedded scenarios ship as package data in ``core/domain/scenarios/``: ``default`` (the
1000 m x 1000 m valley of the console and the studies) and ``small`` (a 400 m map for fast
tests). :func:`load_scenario` takes one of those names or a path. Every mistake in a file is a
:class:`~harps.core.domain.config.ConfigError` naming the file, the key and what was expected.

Coordinates are metres, x east and y north; headings are compass bearings (0 north, 90 east).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from rich.color import Color, ColorParseError
from shapely.geometry import Polygon

from harps.core.domain.config import from_table, read_toml
from harps.core.errors import ConfigError

BUILTIN_SCENARIOS: tuple[str, ...] = ("default", "small")
"""Names of the scenarios shipped with the package."""


@dataclass(frozen=True)
class Area:
    """The search area, a rectangle from (0, 0) to (width, height)."""

    width: float = 1000.0
    """East-west extent in metres."""
    height: float = 1000.0
    """North-south extent in metres."""


@dataclass(frozen=True)
class Roads:
    """The road network: intersections and the straight roads between them."""

    nodes: tuple[tuple[float, float], ...] = ()
    """Intersection positions (x, y); a node's id is its index."""
    edges: tuple[tuple[int, int], ...] = ()
    """Roads as pairs of node ids; roads are two-way."""


@dataclass(frozen=True)
class Region:
    """A true landmark: terrain the operator sees on the map and in the cameras (the robot does not)."""

    name: str = ""
    """The landmark's name as an operator would say it ("Pond")."""
    kind: str = "plains"
    """Terrain kind: farm, neighbourhood, town, mountains, hills, plains, river, lake, pond, woods, ..."""
    polygon: tuple[tuple[float, float], ...] = ()
    """Outline (x, y) in order; need not be convex; the first vertex is not repeated."""
    texture: str = "."
    """One character drawn to fill the region on the map."""
    color: str = "green"
    """Display colour: a Rich colour name ("grey70", "bright_blue"), ``#rrggbb`` or ``rgb(r,g,b)``."""
    foot_speed: float = 1.0
    """True factor on the target's foot speed inside (0 = impassable, 0.5 = slow); the robot learns it from sketches."""


@dataclass(frozen=True)
class Camera:
    """A fixed camera the operator can watch."""

    name: str = ""
    """Display name."""
    position: tuple[float, float] = (0.0, 0.0)
    """Where it stands (x, y)."""
    heading_deg: float = 0.0
    """Compass bearing of the view's centre."""
    fov_deg: float = 60.0
    """Horizontal field of view."""
    range_m: float = 250.0
    """How far it sees."""


@dataclass(frozen=True)
class DroneConfig:
    """The robot: a drone flying between road intersections."""

    start_node: int | None = None
    """Intersection where every trial starts. Leave it out (the default) and each trial draws its
    start from its seed, uniformly over the intersections, as the paper's trials did."""
    speed_mean: float = 15.0
    """Mean flight speed of a macro-action, m/s (the speed of each action is drawn anew)."""
    speed_sd: float = 1.0
    """Standard deviation of the flight speed, m/s."""
    min_speed: float = 5.0
    """Flight speeds are drawn no lower than this, m/s."""
    flight_time_s: float = 600.0
    """Flight time; a trial without capture fails when it runs out."""


@dataclass(frozen=True)
class TargetConfig:
    """The target's hybrid road / foot dynamics and where it starts."""

    road_speed_mean: float = 20.0
    """Mean speed on roads, m/s (drawn every simulated second)."""
    road_speed_sd: float = 5.0
    """Standard deviation of the road speed, m/s."""
    foot_speed_mean: float = 5.0
    """Mean speed on foot, m/s (drawn every simulated second)."""
    foot_speed_sd: float = 1.0
    """Standard deviation of the foot speed, m/s."""
    min_speed: float = 0.5
    """Speeds are drawn no lower than this, m/s."""
    leave_road_per_s: float = 0.01
    """Probability per second that a target on a road leaves it on foot."""
    foot_goal_min_m: float = 60.0
    """Shortest distance of an off-road walk's goal from where it left the road."""
    foot_goal_max_m: float = 250.0
    """Longest distance of an off-road walk's goal from where it left the road."""
    min_start_distance_m: float = 300.0
    """The target starts on a road at least this far from the drone's start node."""


@dataclass(frozen=True)
class SensorConfig:
    """The drone's view-cone sensor, evaluated every simulated second along each flight."""

    cone_deg: float = 30.0
    """Full width of the view cone, centred on the flight heading."""
    capture_m: float = 75.0
    """In the cone and this close: Captured (and the trial ends in success)."""
    detect_m: float = 150.0
    """In the cone and this close (but not captured): Detected."""
    accuracy: float = 0.98
    """Probability that a reading is the true zone; the rest is split evenly over the other two."""


@dataclass(frozen=True)
class RewardConfig:
    """Rewards and discounting."""

    capture: float = 100.0
    """Reward for capturing the target (ends the episode)."""
    question: float = -1.0
    """Reward for asking the operator a question."""
    no_question: float = 0.0
    """Reward for an action without a question."""
    discount_per_s: float = 0.99
    """Discount per simulated second; an action of duration d is discounted by this ** d (the
    default's why: decision record 008)."""


@dataclass(frozen=True)
class HumanConfig:
    """The operator as the robot assumes it: how it reads answers and statements. A simulated
    operator's true behaviour is its own configuration (``harps sim --accuracy``, a study's arms)."""

    RETIRED_KEYS: ClassVar[dict[str, str]] = {
        "accuracy": "the simulated operator's true accuracy is set by harps sim --accuracy or a study's arms;"
        " the robot's is assumed_accuracy",
        "availability": "the simulated operator's true availability is set by harps sim --availability or a"
        " study's arms; the robot's is assumed_availability",
    }
    """Keys this table no longer has, and what to use instead."""

    assumed_accuracy: float = 0.9
    """The accuracy the robot assumes when it fuses answers and statements."""
    assumed_availability: float = 0.9
    """The availability the robot assumes when it plans questions."""
    hedge_factor: float = 0.5
    """A hedged statement ("probably") keeps this fraction of the assumed accuracy above chance."""
    reference_scale_m: float = 50.0
    """How the robot reads which landmark a statement names: as chosen among the sketched landmarks
    (not camera views or map points) with weight ``exp(-d / reference_scale_m)``, ``d`` the
    target's distance from the landmark's outline (0 inside it), so an operator is taken to talk
    about the landmark nearest the target (see ``reference_any``). Denials are read by their
    relation alone (decision record 012)."""
    reference_any: float = 0.2
    """The share of statements the robot assumes name a landmark whatever its distance from the
    target, at least 0.01 so that no statement rules a particle out by the landmark it names; 1
    reads nothing from which landmark a statement names (the paper's model; decision record 012)."""


@dataclass(frozen=True)
class SketchConfig:
    """How a sketch becomes a likelihood model."""

    vertices: int = 4
    """Vertices kept by sequential hull reduction (M; the softmax model has M + 1 classes)."""
    steepness: float = 10.0
    """Softmax steepness per unit of the sketch's frame scale (the square root of its area, or its
    width across where that is smaller, so a thin sketch is as sharp across as a square)."""
    compass_steepness: float = 4.0
    """Steepness of the compass (North/South/East/West) softmax over the unit direction from the
    sketch's nearest point: 4 gives 0.96 straight east of it and 0.5 each way on a diagonal."""
    near_margin: float = 0.5
    """Near means within this fraction of the sketch size (the square root of its area) outside its polygon."""
    min_area_m2: float = 25.0
    """Smaller sketches are refused (a slip of the hand, not a landmark)."""


@dataclass(frozen=True)
class QuestionConfig:
    """Which questions the planner is offered."""

    top_k: int = 5
    """Questions offered per decision: the ones of highest expected information gain, which keeps the
    action space bounded however many sketches there are (decision record 010)."""
    gain_particles: int = 2000
    """Particles (drawn systematically from the belief) used to estimate information gain."""
    answer_window_s: float = 15.0
    """Simulated seconds a question stays open for its answer, across actions, so that a late answer
    still finds it: the robot asks no other question meanwhile, and an answer is read as being about
    the target when it was asked (decision record 011)."""
    recent_statement_s: float = 30.0
    """Simulated seconds after a statement about a label (or the mode) during which the robot asks
    no question about it: it does not ask what the operator has just told it; 0 turns this off."""


@dataclass(frozen=True)
class Scenario:
    """A complete scenario: map, cameras, drone, target, sensors, human, rewards."""

    name: str = "unnamed"
    """Short name shown in the console and logs."""
    description: str = ""
    """One or two sentences about the scenario."""
    area: Area = field(default_factory=Area)
    """The search area."""
    roads: Roads = field(default_factory=Roads)
    """The road network."""
    regions: tuple[Region, ...] = ()
    """True landmarks (terrain)."""
    cameras: tuple[Camera, ...] = ()
    """Fixed cameras."""
    drone: DroneConfig = field(default_factory=DroneConfig)
    """The robot."""
    target: TargetConfig = field(default_factory=TargetConfig)
    """The target."""
    sensor: SensorConfig = field(default_factory=SensorConfig)
    """The drone's sensor."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """Rewards and discount."""
    human: HumanConfig = field(default_factory=HumanConfig)
    """The operator model."""
    sketch: SketchConfig = field(default_factory=SketchConfig)
    """Sketch processing."""
    questions: QuestionConfig = field(default_factory=QuestionConfig)
    """Question selection."""
    source: str = "<memory>"
    """Where the scenario was loaded from (set by the loader; not a file key)."""

    @property
    def node_array(self) -> np.ndarray:
        """Intersections as an (n, 2) array."""
        return np.asarray(self.roads.nodes, dtype=np.float64).reshape(-1, 2)

    @property
    def edge_array(self) -> np.ndarray:
        """Roads as an (m, 2) int64 array of node ids."""
        return np.asarray(self.roads.edges, dtype=np.int64).reshape(-1, 2)

    def region(self, name: str) -> Region:
        """The region called ``name`` (case-insensitive); KeyError listing the names otherwise."""
        for r in self.regions:
            if r.name.casefold() == name.casefold():
                return r
        raise KeyError(f"no region {name!r}; regions: {', '.join(r.name for r in self.regions)}")


def _check(cond: bool, source: str, key: str, message: str) -> None:
    if not cond:
        raise ConfigError(source, key, message)


def _check_range(value: float, lo: float, hi: float, source: str, key: str, what: str = "") -> None:
    _check(lo <= value <= hi, source, key, f"expected {what or 'a value'} between {lo:g} and {hi:g}, got {value:g}")


def _inside(p: tuple[float, float], area: Area) -> bool:
    return 0.0 <= p[0] <= area.width and 0.0 <= p[1] <= area.height


def _check_text(text: str, source: str, key: str) -> None:
    """Names and descriptions are shown on terminals: no control, format or line-break characters."""
    bad = next((ch for ch in text if not ch.isprintable()), None)
    _check(
        bad is None,
        source,
        key,
        f"expected printable text, got the control character U+{ord(bad or ' '):04X}: remove it",
    )


def _is_colour(name: str) -> bool:
    try:
        Color.parse(name)
    except ColorParseError:
        return False
    return True


ASSUMED_LOW, ASSUMED_HIGH = 0.01, 0.99
"""Range of the accuracy and availability the robot may assume of its operator."""
START_DISTANCE_SHARE = 0.05
"""Share of the road network that must lie at least ``min_start_distance_m`` from every start node,
so the target's start can be drawn by rejection in a few rounds."""


def _start_distance_limit(s: Scenario) -> tuple[float, int]:
    """The largest ``min_start_distance_m`` the roads allow, and the start node that sets it: the
    distance from that node beyond which only :data:`START_DISTANCE_SHARE` of the road length lies."""
    nodes = np.asarray(s.roads.nodes, dtype=np.float64).reshape(-1, 2)
    edges = np.asarray(s.roads.edges, dtype=np.int64).reshape(-1, 2)
    steps = (np.arange(20) + 0.5) / 20  # 20 points per road, each standing for a twentieth of its length
    a, b = nodes[edges[:, 0]], nodes[edges[:, 1]]
    points = (a[:, None, :] + steps[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
    weights = np.repeat(np.linalg.norm(b - a, axis=1) / 20, 20)
    starts = range(len(nodes)) if s.drone.start_node is None else [s.drone.start_node]
    best = (math.inf, 0)
    for n in starts:
        d = np.linalg.norm(points - nodes[n], axis=1)
        order = np.argsort(d)[::-1]
        covered = np.cumsum(weights[order])
        limit = float(d[order][np.searchsorted(covered, START_DISTANCE_SHARE * covered[-1])])
        best = min(best, (limit, n))
    return best


def validate(s: Scenario) -> None:
    """Check what the types cannot: ranges, references, geometry, connectivity."""
    src = s.source
    _check(s.area.width > 0 and s.area.height > 0, src, "area", "width and height must be positive")
    nodes, edges = s.roads.nodes, s.roads.edges
    _check(len(nodes) >= 2, src, "roads.nodes", f"expected at least 2 intersections, got {len(nodes)}")
    for i, p in enumerate(nodes):
        _check(
            _inside(p, s.area),
            src,
            f"roads.nodes[{i}]",
            f"{p} lies outside the {s.area.width:g} x {s.area.height:g} m area",
        )
    _check(len(edges) >= 1, src, "roads.edges", "expected at least one road")
    seen: set[tuple[int, int]] = set()
    for i, (a, b) in enumerate(edges):
        key = f"roads.edges[{i}]"
        for v in (a, b):
            _check(0 <= v < len(nodes), src, key, f"node {v} does not exist (nodes are 0..{len(nodes) - 1})")
        _check(a != b, src, key, f"a road must join two different nodes, got [{a}, {b}]")
        pair = (min(a, b), max(a, b))
        _check(pair not in seen, src, key, f"road [{a}, {b}] is listed twice")
        _check(math.dist(nodes[a], nodes[b]) > 1.0, src, key, f"nodes {a} and {b} are less than 1 m apart")
        seen.add(pair)
    # connectivity: every intersection reachable from every other (any may be the drone's start)
    adjacency: dict[int, list[int]] = {i: [] for i in range(len(nodes))}
    for a, b in edges:
        adjacency[a].append(b)
        adjacency[b].append(a)
    start = s.drone.start_node
    _check(
        start is None or 0 <= start < len(nodes),
        src,
        "drone.start_node",
        f"node {start} does not exist (nodes are 0..{len(nodes) - 1}); leave the key out for a random start",
    )
    reached = {0}
    frontier = [0]
    while frontier:
        for nxt in adjacency[frontier.pop()]:
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    missing = sorted(set(range(len(nodes))) - reached)
    _check(
        not missing, src, "roads.edges", f"the road network is not connected: nodes {missing[:10]} cannot be reached"
    )
    _check_text(s.name, src, "name")
    _check_text(s.description, src, "description")
    names: set[str] = set()
    for i, r in enumerate(s.regions):
        key = f"regions[{i}]"
        _check(bool(r.name.strip()), src, f"{key}.name", "expected a non-empty name")
        _check_text(r.name, src, f"{key}.name")
        _check(r.name.casefold() not in names, src, f"{key}.name", f"region name {r.name!r} is used twice")
        names.add(r.name.casefold())
        _check(len(r.polygon) >= 3, src, f"{key}.polygon", f"expected at least 3 vertices, got {len(r.polygon)}")
        for j, p in enumerate(r.polygon):
            _check(_inside(p, s.area), src, f"{key}.polygon[{j}]", f"{p} lies outside the area")
        poly = Polygon(r.polygon)
        _check(
            poly.is_valid and poly.area > 0,
            src,
            f"{key}.polygon",
            "the outline crosses itself or encloses no area; list the vertices in order around the region",
        )
        _check(len(r.texture) == 1, src, f"{key}.texture", f"expected one character, got {r.texture!r}")
        _check(
            r.texture.isprintable() and not r.texture.isspace(),
            src,
            f"{key}.texture",
            f"expected a visible character, got {r.texture!r}",
        )
        _check(_is_colour(r.color), src, f"{key}.color", f"expected a colour name or #rrggbb, got {r.color!r}")
        _check(r.foot_speed >= 0, src, f"{key}.foot_speed", f"expected a factor of at least 0, got {r.foot_speed:g}")
    for i, c in enumerate(s.cameras):
        key = f"cameras[{i}]"
        _check_text(c.name, src, f"{key}.name")
        _check(_inside(c.position, s.area), src, f"{key}.position", f"{c.position} lies outside the area")
        _check_range(c.fov_deg, 1.0, 360.0, src, f"{key}.fov_deg", "a field of view in degrees")
        _check(c.range_m > 0, src, f"{key}.range_m", "expected a positive range in metres")
    d, t, se, h = s.drone, s.target, s.sensor, s.human
    _check(d.speed_mean > 0 and d.speed_sd >= 0 and d.min_speed > 0, src, "drone", "speeds must be positive")
    _check(d.flight_time_s > 0, src, "drone.flight_time_s", "expected a positive flight time")
    _check(
        t.road_speed_mean > 0 and t.foot_speed_mean > 0 and t.min_speed > 0, src, "target", "speeds must be positive"
    )
    _check(t.road_speed_sd >= 0 and t.foot_speed_sd >= 0, src, "target", "speed deviations must be at least 0")
    _check(t.min_start_distance_m >= 0, src, "target.min_start_distance_m", "expected a distance of at least 0 m")
    reach, node = _start_distance_limit(s)
    _check(
        t.min_start_distance_m <= reach,
        src,
        "target.min_start_distance_m",
        f"expected at most {math.floor(reach):g} m (from start node {node} only a twentieth of the roads lie"
        f" farther, and the target's start is drawn from them), got {t.min_start_distance_m:g}",
    )
    _check_range(t.leave_road_per_s, 0.0, 1.0, src, "target.leave_road_per_s", "a probability")
    _check(
        0 < t.foot_goal_min_m <= t.foot_goal_max_m,
        src,
        "target.foot_goal_min_m",
        "expected 0 < foot_goal_min_m <= foot_goal_max_m",
    )
    _check_range(se.cone_deg, 1.0, 180.0, src, "sensor.cone_deg", "a cone width in degrees")
    _check(0 < se.capture_m < se.detect_m, src, "sensor.capture_m", "expected 0 < capture_m < detect_m")
    _check_range(se.accuracy, 1.0 / 3.0, 1.0, src, "sensor.accuracy", "a reading accuracy")
    _check(0 < s.reward.discount_per_s <= 1, src, "reward.discount_per_s", "expected a discount in (0, 1]")
    _check_range(h.hedge_factor, 0.0, 1.0, src, "human.hedge_factor", "a probability")
    # 0 would let one statement naming a far landmark rule out every particle nearer another one
    _check_range(h.reference_any, ASSUMED_LOW, 1.0, src, "human.reference_any", "a probability")
    _check(
        h.reference_scale_m >= 1.0,
        src,
        "human.reference_scale_m",
        f"expected a distance of at least 1 m, got {h.reference_scale_m:g}",
    )
    for key in ("assumed_accuracy", "assumed_availability"):
        # 0 or 1 would make one answer rule out every particle that disagrees: the belief collapses
        _check_range(getattr(h, key), ASSUMED_LOW, ASSUMED_HIGH, src, f"human.{key}", "a probability")
    _check(s.sketch.vertices >= 3, src, "sketch.vertices", f"expected at least 3, got {s.sketch.vertices}")
    # Upper bounds keep every softmax logit (steepness x frame distance) well inside float range.
    _check(0 < s.sketch.steepness <= 1000, src, "sketch.steepness", "expected a steepness in (0, 1000]")
    _check(0 < s.sketch.compass_steepness <= 100, src, "sketch.compass_steepness", "expected a steepness in (0, 100]")
    _check(
        0 < s.sketch.near_margin <= 10, src, "sketch.near_margin", "expected a fraction of the sketch size in (0, 10]"
    )
    _check(
        s.sketch.min_area_m2 >= 1.0,
        src,
        "sketch.min_area_m2",
        f"expected at least 1 m^2 (smaller sketches are slips of the hand), got {s.sketch.min_area_m2:g}",
    )
    _check(s.questions.top_k >= 0, src, "questions.top_k", "expected 0 or more questions")
    _check(s.questions.gain_particles >= 1, src, "questions.gain_particles", "expected at least 1 particle")
    _check(
        math.isfinite(s.questions.answer_window_s) and s.questions.answer_window_s >= 1.0,
        src,
        "questions.answer_window_s",
        "expected at least 1 second",
    )
    _check(
        math.isfinite(s.questions.recent_statement_s) and s.questions.recent_statement_s >= 0.0,
        src,
        "questions.recent_statement_s",
        "expected 0 or more seconds",
    )


def scenario_from_table(table: dict[str, Any], source: str) -> Scenario:
    """A validated scenario from a parsed TOML table."""
    if "source" in table:
        raise ConfigError(source, "source", "is set by the loader; remove it from the file")
    scenario = from_table(Scenario, table, source)
    scenario = dataclasses.replace(scenario, source=source)
    validate(scenario)
    return scenario


def load_scenario(name_or_path: str | Path = "default") -> Scenario:
    """An embedded scenario by name (``default``, ``small``) or a scenario TOML file by path."""
    text = str(name_or_path)
    if text in BUILTIN_SCENARIOS:
        ref = resources.files("harps.core.domain") / "scenarios" / f"{text}.toml"
        with resources.as_file(ref) as path:
            return scenario_from_table(read_toml(path), f"<embedded {text}>")
    return scenario_from_table(read_toml(text), text)
