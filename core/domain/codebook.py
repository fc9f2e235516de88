"""The semantic codebook: the operator's sketches, their likelihood models and the questions they allow.

A sketch goes points -> convex hull -> sequential hull reduction -> softmax relation model
(:mod:`harps.core.domain.softmax`). The codebook is immutable and versioned: adding a sketch
returns a new codebook with a higher version, and the model built from it is a new model.
Labels are unique regardless of case. Questions are the mode question ("Is the target on a
road?") followed by every relation of every sketch, in sketch order, so adding a sketch never
renumbers the questions that existed before it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from harps.core.domain.dynamics import MODE, ROAD, TARGET_X, TARGET_Y
from harps.core.domain.geometry import convex_hull, distances_to_polygon, reduce_hull, signed_area
from harps.core.domain.scenario import Area, Camera, SketchConfig
from harps.core.domain.softmax import (
    FIRST_COMPASS,
    INSIDE,
    NEAR,
    RELATIONS,
    RelationModel,
    class_probability,
    compass_probability,
    outward_direction,
    relation_model,
)
from harps.core.errors import GeometryError, SketchError
from harps.core.pomdp.kernel import refcount_free
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

ON_ROAD = len(RELATIONS)
"""Relation id of the mode question: is the target on a road?"""
RELATION_NAMES: tuple[str, ...] = RELATIONS + ("road",)
"""Every relation a question or statement can use, index = relation id."""

SPEED_WORDS: dict[str, float] = {"impassable": 0.0, "slow": 0.5, "fast": 1.5}
"""Metadata words and the walking speed factor each means."""
MAX_SPEED_FACTOR = 3.0
MAX_LABEL_LENGTH = 40
_RESERVED_FIRST_WORDS = ("of", "to")  # would make "North of <label>" ambiguous


CAMERA_LABEL = re.compile(r"^cam ([1-9][0-9]{0,2})$", re.IGNORECASE)
"""The label of a camera's view as a reference region: "cam 3"."""
POINT_LABEL = re.compile(r"^(-?[0-9]+(?:\.[0-9]+)?),(-?[0-9]+(?:\.[0-9]+)?)$")
"""The label of a point reference: "430,210"."""
POINT_RADIUS_M = 75.0
"""A point reference is the disc of this radius around it ("near" meaning within about the capture range)."""


def reference_phrase(relation: str, label: str | None) -> str | None:
    """How a statement or question about a reference region reads: "seen by cam 3" for the inside
    of a camera's view, "near 430,210" for the inside of a point's disc; None otherwise."""
    if relation != "inside" or label is None:
        return None
    if CAMERA_LABEL.match(label):
        return f"seen by {label}"
    if POINT_LABEL.match(label):
        return f"near {label}"
    return None


def camera_view(camera: Camera) -> np.ndarray:
    """The sector a camera sees, out to its range: its position, then 9 points along the arc
    (compass bearings clockwise from north). Views wider than 179 degrees are drawn at 179, so
    the sector stays convex."""
    half = min(camera.fov_deg, 179.0) / 2.0
    angles = np.radians(camera.heading_deg - half + np.linspace(0.0, 2.0 * half, 9))
    x, y = camera.position
    arc = np.column_stack([x + camera.range_m * np.sin(angles), y + camera.range_m * np.cos(angles)])
    return np.vstack([np.array([[x, y]], dtype=np.float64), arc])


def _on_map(points: np.ndarray, area: Area) -> np.ndarray:
    """``points`` moved onto the map where they lie off it."""
    return np.column_stack([np.clip(points[:, 0], 0.0, area.width), np.clip(points[:, 1], 0.0, area.height)])


def reference_outline(label: str, area: Area, cameras: tuple[Camera, ...]) -> tuple[np.ndarray, str] | None:
    """(outline points, source) of the reference region ``label`` names: a camera's view (the
    sector it sees, out to its range, clipped to the map) or a point's disc; None for a sketch label.
    :class:`SketchError` for a camera the scenario lacks or a point off the map."""
    cam = CAMERA_LABEL.match(label)
    if cam is not None:
        index = int(cam.group(1))
        if index > len(cameras):
            raise SketchError(f"there is no camera {index}: the scenario has cameras 1 to {len(cameras)}")
        return _on_map(camera_view(cameras[index - 1]), area), "camera"
    point = POINT_LABEL.match(label)
    if point is not None:
        x, y = float(point.group(1)), float(point.group(2))
        if not (0.0 <= x <= area.width and 0.0 <= y <= area.height):
            raise SketchError(f"point {x:g},{y:g} lies outside the map (0..{area.width:g} x 0..{area.height:g})")
        angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        disc = np.column_stack([x + POINT_RADIUS_M * np.cos(angles), y + POINT_RADIUS_M * np.sin(angles)])
        return _on_map(disc, area), "point"
    return None


def normalise_label(label: str) -> str:
    """The label with surrounding spaces removed and runs of whitespace made single spaces."""
    return " ".join(str(label).split())


def check_label(label: str) -> str:
    """The normalised label, or :class:`SketchError` saying why it cannot name a sketch."""
    text = normalise_label(label)
    if not text:
        raise SketchError("a sketch needs a label: name the landmark, e.g. 'Pond'")
    if len(text) > MAX_LABEL_LENGTH:
        raise SketchError(f"label {text!r} is longer than {MAX_LABEL_LENGTH} characters: use a shorter name")
    if not any(ch.isalnum() for ch in text):
        raise SketchError(f"label {text!r} has no letter or digit: use a name an operator can type")
    hidden = next((ch for ch in text if not ch.isprintable()), None)
    if hidden is not None:
        # C0 and C1 controls, DEL and the invisible bidi formatting characters all fail isprintable:
        # on a terminal they would act, or reorder the label, instead of being seen.
        raise SketchError(
            f"label {text!r} contains U+{ord(hidden):04X}, a control or formatting character that cannot be "
            "shown: type the name again without it"
        )
    if text[-1] in ".?!":
        raise SketchError(f"label {text!r} ends with punctuation: drop the final {text[-1]!r}")
    if text.split()[0].casefold() in _RESERVED_FIRST_WORDS:
        raise SketchError(f"label {text!r} starts with {text.split()[0]!r}, which statements use: rename it")
    return text


def parse_speed(word: str) -> float | None:
    """A metadata word as a walking speed factor: slow, fast, impassable, normal or ``speed=X``."""
    w = word.strip().casefold()
    if w in ("", "normal"):
        return None
    if w in SPEED_WORDS:
        return SPEED_WORDS[w]
    m = re.fullmatch(r"speed\s*=\s*([0-9]*\.?[0-9]+)", w)
    if m:
        value = float(m.group(1))
        if value <= MAX_SPEED_FACTOR:
            return value
        raise SketchError(f"speed={value:g} is too fast: use a factor between 0 and {MAX_SPEED_FACTOR:g}")
    raise SketchError(
        f"unknown sketch metadata {word!r}: use slow, fast, impassable or speed=X (0 to {MAX_SPEED_FACTOR:g})"
    )


@dataclass(frozen=True)
class Sketch:
    """One operator sketch and the likelihood model made from it."""

    label: str
    """The landmark's name as the operator typed it."""
    points: np.ndarray
    """The raw points drawn, (n, 2) map metres."""
    hull: np.ndarray
    """Their convex hull, counter-clockwise."""
    vertices: np.ndarray
    """The hull reduced to at most M vertices (the polygon of the model)."""
    speed_factor: float | None
    """Walking speed factor inside (metadata), or None for no change."""
    relations: RelationModel
    """Likelihoods of Inside, Near, North, South, East, West."""

    @property
    def area(self) -> float:
        """Area of the reduced polygon, m^2."""
        return signed_area(self.vertices)


def make_sketch(
    label: str,
    points: np.ndarray | Sequence[Sequence[float]],
    config: SketchConfig,
    area: Area,
    speed_factor: float | None = None,
) -> Sketch:
    """Points -> hull -> reduced polygon -> relation model; :class:`SketchError` for degenerate input."""
    text = check_label(label)
    pts = np.array(points, dtype=np.float64)  # a copy: it is made read-only below
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise SketchError("a sketch is a list of (x, y) points: give at least 3")
    if not np.all(np.isfinite(pts)):
        raise SketchError("a sketch point is not a finite number")
    outside = (pts[:, 0] < 0) | (pts[:, 0] > area.width) | (pts[:, 1] < 0) | (pts[:, 1] > area.height)
    if np.any(outside):
        bad = pts[int(np.argmax(outside))]
        raise SketchError(
            f"point ({bad[0]:g}, {bad[1]:g}) lies outside the map (0..{area.width:g} x 0..{area.height:g}): "
            "keep the sketch on the map"
        )
    if speed_factor is not None and not 0.0 <= speed_factor <= MAX_SPEED_FACTOR:
        raise SketchError(f"speed factor {speed_factor:g} must lie between 0 and {MAX_SPEED_FACTOR:g}")
    try:
        hull = convex_hull(pts)
    except GeometryError as exc:
        raise SketchError(str(exc)) from None
    vertices = reduce_hull(hull, max(3, config.vertices))
    if signed_area(vertices) < config.min_area_m2:
        raise SketchError(
            f"sketch {text!r} encloses {signed_area(vertices):.1f} m^2, less than {config.min_area_m2:g} m^2: "
            "draw around the whole landmark"
        )
    model = relation_model(vertices, config.steepness, config.near_margin, config.compass_steepness)
    for array in (pts, hull, vertices):  # a sketch is immutable: the console and the log share its arrays
        array.setflags(write=False)
    return Sketch(label=text, points=pts, hull=hull, vertices=vertices, speed_factor=speed_factor, relations=model)


@dataclass(frozen=True)
class Question:
    """A yes/no question to the operator: a relation to a sketch, or the mode question."""

    relation: str
    """One of RELATION_NAMES ("road" for the mode question)."""
    label: str | None = None
    """The sketch's label; None for the mode question."""

    def render(self) -> str:
        """The question as the operator reads it."""
        if self.relation == "road":
            return "Is the target on a road?"
        reference = reference_phrase(self.relation, self.label)
        if reference is not None:
            return f"Is the target {reference}?"
        phrase = self.relation.capitalize() + " of" if self.relation in RELATIONS[2:] else self.relation
        return f"Is the target {phrase} {self.label}?"


class SemanticParams(NamedTuple):
    """The codebook's models as the compiled code reads them (one row per sketch, one per question)."""

    frames: np.ndarray
    """(S, 4) centre x, centre y, scale of each sketch's frame, and its compass steepness."""
    classes: np.ndarray
    """(S, C, 3) softmax weights of each reduced polygon, padded."""
    class_counts: np.ndarray
    """(S,) classes used per sketch."""
    near: np.ndarray
    """(S, C, 3) weights of the inflated polygon (Near)."""
    near_counts: np.ndarray
    """(S,) classes used per Near model."""
    outlines: np.ndarray
    """(S, V, 2) each reduced polygon in its frame's coordinates, padded (compass directions)."""
    outline_counts: np.ndarray
    """(S,) vertices used per outline."""
    question_sketch: np.ndarray
    """(Q,) sketch of each question, -1 for the mode question."""
    question_relation: np.ndarray
    """(Q,) relation id of each question."""


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _relation_in_frame(
    relation: int,
    weights: np.ndarray,
    n_classes: int,
    outline: np.ndarray,
    n_vertices: int,
    compass_steepness: float,
    u: float,
    v: float,
) -> float:
    """``p(relation | u, v)`` for a sketch's relation at frame point (u, v) (not the mode relation).

    Inside and Near are the interior class of their softmax model (``weights``: the polygon's, or
    the inflated polygon's for Near); a compass relation is the exterior mass times the compass
    softmax over the direction from the polygon's ``outline``. Inlined into its callers, so the
    per-particle loop below makes no calls.
    """
    inside = class_probability(weights, n_classes, 0, u, v)
    if relation == INSIDE or relation == NEAR:  # noqa: SIM109 - two comparisons compile simpler than a tuple test
        return inside
    dx, dy = outward_direction(outline, n_vertices, u, v)
    return (1.0 - inside) * compass_probability(compass_steepness, relation - FIRST_COMPASS, dx, dy)


@njit(cache=CACHE_KERNELS, nogil=True)
def relation_truth(sp: SemanticParams, question: int, x: float, y: float, mode: float) -> float:
    """The truth model ``p(s)`` of a question's relation for a target at (x, y) in ``mode``.

    The compiled counterpart of :meth:`~harps.core.domain.softmax.RelationModel.probability`
    (which the tests check it against). Takes scalars, not a state row: a row view per particle
    cost more than the softmax itself.
    """
    rel = sp.question_relation[question]
    if rel == ON_ROAD:
        return 1.0 if mode == ROAD else 0.0
    k = sp.question_sketch[question]
    u = (x - sp.frames[k, 0]) / sp.frames[k, 2]
    v = (y - sp.frames[k, 1]) / sp.frames[k, 2]
    near = rel == NEAR
    return _relation_in_frame(
        rel,
        sp.near[k] if near else sp.classes[k],
        sp.near_counts[k] if near else sp.class_counts[k],
        sp.outlines[k],
        sp.outline_counts[k],
        sp.frames[k, 3],
        u,
        v,
    )


@refcount_free
def relation_truths(sp: SemanticParams, question: int, states: np.ndarray, out: np.ndarray) -> None:
    """:func:`relation_truth` for every row of ``states``, into ``out``.

    Compiled without reference counting: numba would otherwise count the codebook's arrays on
    every particle, which cost more than the softmax itself (decision record 014).
    """
    n = states.shape[0]
    rel = sp.question_relation[question]
    if rel == ON_ROAD:
        for i in range(n):
            out[i] = 1.0 if states[i, MODE] == ROAD else 0.0
        return
    k = sp.question_sketch[question]
    cx = sp.frames[k, 0]
    cy = sp.frames[k, 1]
    scale = sp.frames[k, 2]
    steep = sp.frames[k, 3]
    weights = sp.near[k] if rel == NEAR else sp.classes[k]
    count = sp.near_counts[k] if rel == NEAR else sp.class_counts[k]
    outline = sp.outlines[k]
    corners = sp.outline_counts[k]
    for i in range(n):
        u = (states[i, TARGET_X] - cx) / scale
        v = (states[i, TARGET_Y] - cy) / scale
        out[i] = _relation_in_frame(rel, weights, count, outline, corners, steep, u, v)


@njit(cache=CACHE_KERNELS, nogil=True)
def state_truth(sp: SemanticParams, question: int, s: np.ndarray) -> float:
    """:func:`relation_truth` for the target of state vector ``s``."""
    return relation_truth(sp, question, s[TARGET_X], s[TARGET_Y], s[MODE])


@dataclass(frozen=True)
class Codebook:
    """An immutable, versioned set of sketches."""

    sketches: tuple[Sketch, ...] = ()
    """The sketches in the order they were made."""
    version: int = 0
    """Incremented by every change."""
    retired: frozenset[str] = frozenset()
    """Labels (casefolded) whose questions the robot no longer asks: the operator removed them
    (see :meth:`retire`). Their sketches stay, so statements and past answers keep their meaning."""

    @property
    def labels(self) -> tuple[str, ...]:
        """Every label, in sketch order."""
        return tuple(s.label for s in self.sketches)

    def find(self, label: str) -> Sketch | None:
        """The sketch called ``label`` regardless of case, or None."""
        key = normalise_label(label).casefold()
        for s in self.sketches:
            if s.label.casefold() == key:
                return s
        return None

    def add(self, sketch: Sketch) -> Codebook:
        """A new codebook with ``sketch`` added; :class:`SketchError` if its label is taken."""
        existing = self.find(sketch.label)
        if existing is not None:
            raise SketchError(
                f"a sketch called {existing.label!r} exists already (labels ignore case): choose another name"
            )
        return Codebook(self.sketches + (sketch,), self.version + 1, self.retired)

    def retire(self, label: str) -> Codebook:
        """A new codebook whose questions about ``label`` are no longer offered; :class:`SketchError`
        when there is no such sketch or it is retired already."""
        sketch = self.find(label)
        if sketch is None:
            raise SketchError(f"no sketch called {label!r}; sketches: {', '.join(self.labels) or 'none yet'}")
        key = sketch.label.casefold()
        if key in self.retired:
            raise SketchError(f"the robot already asks nothing about {sketch.label!r}")
        return Codebook(self.sketches, self.version + 1, self.retired | {key})

    def landmarks(self) -> list[int]:
        """Indices of the sketches of landmarks: every sketch but a camera's view and a point's disc
        (references an operator picks by what a camera shows or by coordinates, not by nearness)."""
        return [
            i for i, s in enumerate(self.sketches) if not (CAMERA_LABEL.match(s.label) or POINT_LABEL.match(s.label))
        ]

    def landmark_distances(self, points: np.ndarray) -> np.ndarray:
        """Distance from every row of ``points`` (``(N, 2)``) to each landmark's outline
        (:meth:`landmarks` order; 0 inside it), ``(N, K)``: how a person judges which landmark is
        nearest, so that a point by the end of a long river is near the river, not the field
        beside the river's middle (decision record 013)."""
        polygons = [self.sketches[i].vertices for i in self.landmarks()]
        out = np.empty((len(points), len(polygons)))
        for k, polygon in enumerate(polygons):
            out[:, k] = distances_to_polygon(points, polygon)
        return out

    def nearest(self, x: float, y: float) -> Sketch | None:
        """The landmark nearest (x, y) by :meth:`landmark_distances`, or None without landmarks."""
        landmarks = self.landmarks()
        if not landmarks:
            return None
        d = self.landmark_distances(np.array([[x, y]], dtype=np.float64))[0]
        return self.sketches[landmarks[int(np.argmin(d))]]

    def sketch_index(self, question: int) -> int | None:
        """The index of the sketch question id ``question`` is about, or None for the mode question."""
        return None if question < 1 else (question - 1) // len(RELATIONS)

    def askable(self) -> np.ndarray:
        """Per question id (see :meth:`questions`): may the robot ask it? False for a retired sketch's."""
        out = [True]
        for s in self.sketches:
            out.extend([s.label.casefold() not in self.retired] * len(RELATIONS))
        return np.array(out, dtype=bool)

    def questions(self) -> tuple[Question, ...]:
        """The mode question, then relation x label for every sketch."""
        out = [Question("road")]
        for s in self.sketches:
            out.extend(Question(rel, s.label) for rel in RELATIONS)
        return tuple(out)

    def relation_question_ids(self, label: str) -> list[int]:
        """Question ids of the six relations of the sketch called ``label`` (any case), in ``RELATIONS`` order."""
        sketch = self.find(label)
        if sketch is None:
            raise SketchError(f"no sketch called {label!r}; sketches: {', '.join(self.labels) or 'none yet'}")
        index = self.sketches.index(sketch)
        return [1 + len(RELATIONS) * index + r for r in range(len(RELATIONS))]

    def question_id(self, question: Question) -> int:
        """The index of ``question`` in :meth:`questions` (labels compared ignoring case)."""
        sketch = None if question.label is None else self.find(question.label)
        if question.label is not None and sketch is None:
            raise SketchError(f"no sketch called {question.label!r}; sketches: {', '.join(self.labels) or 'none yet'}")
        canonical = Question(question.relation, None if sketch is None else sketch.label)
        try:
            return self.questions().index(canonical)
        except ValueError:
            raise SketchError(f"no question {canonical.render()!r} in the codebook") from None

    def semantic_params(self) -> SemanticParams:
        """Pack the models for the compiled planner and filter."""
        n = len(self.sketches)
        width = max((s.relations.classes.n_classes for s in self.sketches), default=1)
        width = max(width, max((s.relations.near.n_classes for s in self.sketches), default=1))
        frames = np.zeros((n, 4))
        classes = np.zeros((n, width, 3))
        near = np.zeros((n, width, 3))
        class_counts = np.zeros(n, dtype=np.int64)
        near_counts = np.zeros(n, dtype=np.int64)
        outlines = np.zeros((n, max((len(s.vertices) for s in self.sketches), default=1), 2))
        outline_counts = np.zeros(n, dtype=np.int64)
        for i, s in enumerate(self.sketches):
            c, m = s.relations.classes, s.relations.near
            frames[i] = (c.centre[0], c.centre[1], c.scale, s.relations.compass_steepness)
            classes[i, : c.n_classes] = c.weights
            near[i, : m.n_classes] = m.weights
            class_counts[i] = c.n_classes
            near_counts[i] = m.n_classes
            outlines[i, : len(s.relations.outline)] = s.relations.outline
            outline_counts[i] = len(s.relations.outline)
        qs = self.questions()
        index = {s.label: i for i, s in enumerate(self.sketches)}
        q_sketch = np.array([-1 if q.label is None else index[q.label] for q in qs], dtype=np.int64)
        q_rel = np.array([RELATION_NAMES.index(q.relation) for q in qs], dtype=np.int64)
        return SemanticParams(
            frames, classes, class_counts, near, near_counts, outlines, outline_counts, q_sketch, q_rel
        )
