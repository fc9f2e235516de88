"""How right the operator was: the paper's softmax and compass accuracies (Sec. VI) from a session log.

An *observation* is a Yes or No answer (Null is no observation) or a volunteered statement. Each
carries, as logged, its relation, the sketch's label, whether it is positive (Yes, or a statement
not negated), the relation model at the true target (``truth_probability``), the six relation
models of that sketch at the true target (``label_probabilities``: inside, near, north, south,
east, west; [] for the mode relation "road") and the true target position. Hedging ("probably")
does not change what was claimed, so hedged statements count like plain ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from harps.analysis.session_log import LABEL_PROBABILITY_COLUMNS
from harps.core.domain.geometry import centroid, distance_to_polygon, signed_area
from harps.core.domain.scenario import SketchConfig

NEAR_MARGIN = SketchConfig().near_margin
"""Near, for the compass heuristic: within this many sketch sizes (sqrt of the area) of the polygon,
the margin of the scenarios' Near model by default."""

ROAD = "road"


@dataclass(frozen=True)
class Observation:
    """One thing the operator told the robot, with the truth it is judged against."""

    t: float
    relation: str
    label: str
    positive: bool
    """Yes, or a statement that is not negated."""
    truth_probability: float
    label_probabilities: tuple[float, ...]
    target_x: float
    target_y: float


def _label_probabilities(row: Any) -> tuple[float, ...]:
    """The six relation models of the row's sketch (:data:`LABEL_PROBABILITY_COLUMNS`), () for none."""
    values = tuple(float(getattr(row, column)) for column in LABEL_PROBABILITY_COLUMNS)
    return () if any(math.isnan(v) for v in values) else values


def observations(frames: dict[str, pd.DataFrame]) -> list[Observation]:
    """The Yes/No answers and the statements of a loaded session, in time order (answers first at a tie)."""
    out: list[Observation] = []
    answers = frames["harps/answer"]
    for t, row in zip(answers.index, answers.itertuples(index=False), strict=False):
        if row.answer in ("yes", "no"):
            out.append(
                Observation(
                    float(t),
                    row.relation,
                    row.label,
                    row.answer == "yes",
                    float(row.truth_probability),
                    _label_probabilities(row),
                    float(row.target_x),
                    float(row.target_y),
                )
            )
    statements = frames["harps/statement"]
    for t, row in zip(statements.index, statements.itertuples(index=False), strict=False):
        out.append(
            Observation(
                float(t),
                row.relation,
                row.label,
                not bool(row.negated),
                float(row.truth_probability),
                _label_probabilities(row),
                float(row.target_x),
                float(row.target_y),
            )
        )
    out.sort(key=lambda o: o.t)  # stable: answers before statements at the same time
    return out


def softmax_term(obs: Observation) -> float | None:
    """``p_o / p_max`` of one observation; None when ``p_max`` is 0 (no claim about that sketch could hold).

    Positive: ``p_o`` = truth_probability, ``p_max`` = max(label_probabilities). Negative (No, or
    negated): ``p_o`` = 1 - truth_probability, ``p_max`` = max(1 - p). The mode relation ("road",
    no label probabilities): ``p_max`` = 1.
    """
    p_o = obs.truth_probability if obs.positive else 1.0 - obs.truth_probability
    p_max = max(p if obs.positive else 1.0 - p for p in obs.label_probabilities) if obs.label_probabilities else 1.0
    return None if p_max <= 0.0 else p_o / p_max


def softmax_accuracy(obs: list[Observation]) -> float:
    """The paper's softmax accuracy ``(1/N) sum_o p_o / p_max`` (see :func:`softmax_term`); NaN with no observation."""
    terms = [x for x in map(softmax_term, obs) if x is not None]
    return math.fsum(terms) / len(terms) if terms else math.nan


def sketch_polygons(sketches: pd.DataFrame) -> dict[str, list[tuple[float, np.ndarray]]]:
    """Every logged sketch's reduced polygon ((n, 2) vertices) by case-folded label, as (time added,
    polygon), oldest first."""
    out: dict[str, list[tuple[float, np.ndarray]]] = {}
    for t, row in zip(sketches.index, sketches.itertuples(index=False), strict=True):
        flat = list(row.vertices)
        if len(flat) < 6:
            continue  # not a polygon; a broken message should not stop the rest
        ring = np.asarray(flat[: len(flat) // 2 * 2], dtype=np.float64).reshape(-1, 2)
        out.setdefault(str(row.label).casefold(), []).append((float(t), ring))
    return out


def _polygon_at(polygons: dict[str, list[tuple[float, np.ndarray]]], label: str, t: float) -> np.ndarray | None:
    """The sketch called ``label`` as it was at time ``t`` (the latest drawn by then, else the first drawn)."""
    versions = polygons.get(label.casefold())
    if not versions:
        return None
    before = [p for added, p in versions if added <= t]
    return before[-1] if before else versions[0][1]


def compass_holds(obs: Observation, polygon: np.ndarray | None) -> bool | None:
    """Whether the claim is true under the crude compass heuristic; None when it cannot be judged.

    North/south/east/west: the true target lies on that side of the sketch's centroid (y greater is
    north, x greater is east). Inside: the target is in the reduced polygon (its boundary counts).
    Near: the target is within ``NEAR_MARGIN`` x sqrt(area) of the polygon (inside counts as near).
    Road: ``truth_probability`` is 1 (it is an indicator, so >= 0.5 is the same test, safe against
    rounding). A negative observation holds when the relation does not. Without a logged sketch of
    that label, or for an unknown relation, there is nothing to judge.
    """
    x, y = obs.target_x, obs.target_y
    if obs.relation == ROAD:
        holds = obs.truth_probability >= 0.5
    elif polygon is None:
        return None
    elif obs.relation in ("north", "south", "east", "west"):
        cx, cy = centroid(polygon)
        holds = {"north": y > cy, "south": y < cy, "east": x > cx, "west": x < cx}[obs.relation]
    elif obs.relation == "inside":
        holds = distance_to_polygon(x, y, polygon) <= 1e-9  # the boundary counts as inside
    elif obs.relation == "near":
        holds = distance_to_polygon(x, y, polygon) <= NEAR_MARGIN * math.sqrt(abs(signed_area(polygon)))
    else:
        return None
    return holds if obs.positive else not holds


def compass_accuracy(obs: list[Observation], sketches: pd.DataFrame) -> float:
    """The paper's compass accuracy ``(1/N) sum_o [p_o != 0]`` under :func:`compass_holds`; NaN with nothing judged."""
    polygons = sketch_polygons(sketches)
    judged = [compass_holds(o, _polygon_at(polygons, o.label, o.t)) for o in obs]
    known = [h for h in judged if h is not None]
    return sum(known) / len(known) if known else math.nan
