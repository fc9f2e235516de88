"""The simulated operator (paper section V): sketches of the true landmarks, answers, statements.

It sees what an operator sees, the true terrain and (through the cameras) the true target,
and errs like the robot's human sensor model says a human errs:

- **Sketches** come at exponentially distributed intervals (mean ``sketch_interval_s``), each
  around a landmark not sketched yet, chosen at random. A sketch has Poisson(3) + 3 points
  spread around the landmark's outline with angular and radial noise; the codebook's pipeline
  then takes their convex hull and reduces it. Landmarks that change walking speed are tagged
  with their true factor (impassable water, slow woods), as an operator who can see them would.
- **Answers** agree with the question's relation model at the true target with the true
  accuracy, and come at all with the true availability, after a short exponential latency.
- **Statements** are volunteered at exponential intervals (mean ``statement_interval_s``) about
  the sketched landmark nearest the target: the relation most true of it, stated correctly
  with the true accuracy and negated otherwise; some are about the target's mode instead.

The robot's assumed accuracy and availability are the scenario's ``assumed_*`` values; the ones
here are the truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from harps.core.domain.codebook import RELATION_NAMES, Codebook, Sketch, make_sketch
from harps.core.domain.geometry import centroid, convex_hull
from harps.core.domain.scenario import Region, Scenario
from harps.core.domain.sensors import NULL, sample_answer
from harps.core.domain.statements import Statement
from harps.core.errors import SettingError, SketchError

_AREA_TRIES = 20  # extra areas tried per sketch before giving up (a try fails when noise makes it degenerate)


@dataclass(frozen=True)
class SimulatedHumanConfig:
    """How the simulated operator behaves."""

    accuracy: float = 0.9
    """True probability that an answer or statement agrees with the truth model."""
    availability: float = 0.9
    """True probability that a question is answered at all."""
    sketch_interval_s: float | None = 60.0
    """Mean simulated seconds between sketches; None for no sketches."""
    statement_interval_s: float | None = 45.0
    """Mean simulated seconds between volunteered statements (passive and both modes); None for none."""
    answer_latency_s: float = 2.0
    """Mean simulated seconds an answer takes (exponential)."""
    extra_vertices_mean: float = 3.0
    """A sketch has 3 + Poisson(this) points."""
    angular_noise_deg: float = 8.0
    """Standard deviation of each point's angle about the landmark's centre."""
    radial_noise: float = 0.12
    """Standard deviation of each point's distance from the centre, as a fraction of it."""
    hedge_probability: float = 0.15
    """Fraction of statements said with "probably"."""
    mode_statement_probability: float = 0.2
    """Fraction of statements about the target's mode rather than a landmark."""
    max_sketches: int | None = None
    """Stop after this many sketches; None for no limit."""
    extra_areas: bool = False
    """Once every landmark is sketched, go on sketching areas around random intersections
    ("Area 1", ...), as the paper's operators sketched around cameras or where they thought
    the target was; needed for more sketches than the map has landmarks."""

    def __post_init__(self) -> None:
        for name in ("accuracy", "availability", "hedge_probability", "mode_statement_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise SettingError(f"simulated human: {name} must lie in [0, 1], got {value}")
        for name in ("sketch_interval_s", "statement_interval_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise SettingError(f"simulated human: {name} must be positive or None, got {value}")
        if self.max_sketches is not None and self.max_sketches < 0:
            raise SettingError(f"simulated human: max_sketches must be non-negative or None, got {self.max_sketches}")
        if self.answer_latency_s < 0:
            raise SettingError(f"simulated human: answer_latency_s must be non-negative, got {self.answer_latency_s}")


def sketch_points(
    region: Region,
    extra_vertices_mean: float,
    angular_noise_deg: float,
    radial_noise: float,
    width: float,
    height: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Noisy points around a landmark's outline: 3 + Poisson(mean) of them, clipped to the map.

    Points sit at evenly spaced fractions of the outline's convex hull perimeter (random phase),
    then each is turned about the centre and moved along its radius by the noise.
    """
    hull = convex_hull(np.asarray(region.polygon, dtype=np.float64))
    centre = centroid(hull)
    n = 3 + int(rng.poisson(extra_vertices_mean))
    closed = np.vstack([hull, hull[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    at = (rng.random() + np.arange(n) / n) % 1.0 * cum[-1]
    k = np.minimum(np.searchsorted(cum, at, side="right") - 1, len(seg) - 1)
    frac = (at - cum[k]) / seg[k]
    on_outline = closed[k] + frac[:, None] * (closed[k + 1] - closed[k])
    rel = on_outline - centre
    angle = np.arctan2(rel[:, 1], rel[:, 0]) + np.radians(angular_noise_deg) * rng.standard_normal(n)
    radius = np.hypot(rel[:, 0], rel[:, 1]) * np.maximum(0.05, 1.0 + radial_noise * rng.standard_normal(n))
    pts: np.ndarray = centre + np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    pts[:, 0] = np.clip(pts[:, 0], 0.0, width)
    pts[:, 1] = np.clip(pts[:, 1], 0.0, height)
    return pts


class SimulatedHuman:
    """One simulated operator for one trial, drawing from its own random stream."""

    def __init__(self, scenario: Scenario, config: SimulatedHumanConfig, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.config = config
        self.rng = rng
        self._landmarks = [scenario.regions[i] for i in rng.permutation(len(scenario.regions))]
        self._areas = 0
        self.sketches_made = 0
        self.next_sketch_t = self._after(0.0, config.sketch_interval_s)
        self.next_statement_t = self._after(0.0, config.statement_interval_s)

    def _after(self, t: float, mean: float | None) -> float:
        return math.inf if mean is None else t + float(self.rng.exponential(mean))

    def sketch(self, t: float, codebook: Codebook) -> Sketch | None:
        """The sketch due by time ``t``, if one is (and a landmark is left to sketch)."""
        if t < self.next_sketch_t:
            return None
        self.next_sketch_t = self._after(self.next_sketch_t, self.config.sketch_interval_s)
        c, s = self.config, self.scenario
        if c.max_sketches is not None and self.sketches_made >= c.max_sketches:
            return None
        for _ in range(len(self._landmarks) + (_AREA_TRIES if c.extra_areas else 0)):
            region = self._landmarks.pop(0) if self._landmarks else self._area() if c.extra_areas else None
            if region is None:
                break
            if codebook.find(region.name) is not None:
                continue
            points = sketch_points(
                region,
                c.extra_vertices_mean,
                c.angular_noise_deg,
                c.radial_noise,
                s.area.width,
                s.area.height,
                self.rng,
            )
            factor = None if region.foot_speed == 1.0 else float(region.foot_speed)
            try:
                sketch = make_sketch(region.name, points, s.sketch, s.area, factor)
            except SketchError:
                continue  # too thin or too small after the noise: an operator would sketch another one
            self.sketches_made += 1
            return sketch
        return None

    def _area(self) -> Region:
        """An area of 50 to 120 m radius around a random intersection, as an extra sketch."""
        self._areas += 1
        nodes = self.scenario.node_array
        cx, cy = nodes[int(self.rng.integers(len(nodes)))]
        r = float(self.rng.uniform(50.0, 120.0))
        angles = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
        polygon = tuple((float(cx + r * math.cos(a)), float(cy + r * math.sin(a))) for a in angles)
        return Region(name=f"Area {self._areas}", kind="area", polygon=polygon)

    def answer(self, truth_probability: float) -> tuple[int, float]:
        """(answer, latency in seconds) to a question whose relation model at the target is given."""
        answer = int(sample_answer(float(truth_probability), self.config.accuracy, self.config.availability, self.rng))
        latency = 0.0 if answer == NULL else float(self.rng.exponential(self.config.answer_latency_s))
        return answer, latency

    def statement(
        self,
        t: float,
        codebook: Codebook,
        target: tuple[float, float],
        on_road: bool,
        label_truths: Callable[[str], Sequence[float]],
    ) -> Statement | None:
        """The statement due by time ``t``, if one is.

        ``label_truths(label)`` gives a sketch's six relation models at the true target
        (``RELATIONS`` order); the statement is about the landmark nearest the target
        (:meth:`Codebook.nearest`), or about the target's mode when the codebook holds no landmark.
        """
        if t < self.next_statement_t:
            return None
        self.next_statement_t = self._after(self.next_statement_t, self.config.statement_interval_s)
        c = self.config
        correct = bool(self.rng.random() < c.accuracy)
        hedged = bool(self.rng.random() < c.hedge_probability)
        nearest = codebook.nearest(*target)
        if nearest is None or self.rng.random() < c.mode_statement_probability:
            return Statement("road", None, negated=(on_road != correct), hedged=hedged)
        relation = RELATION_NAMES[int(np.argmax(label_truths(nearest.label)))]
        return Statement(relation, nearest.label, negated=not correct, hedged=hedged)
