"""The robot's belief during a mission: every observation fused as it comes, and reported.

:class:`BeliefTracker` owns the particle belief and the filter's random stream. Each update
takes the model the observation is about (the current one: sketches and offered questions
change it) and returns the :class:`~harps.core.mission.events.BeliefSummary` the log and the
console show. :meth:`BeliefTracker.grid` is the heatmap logged at each decision.
"""

from __future__ import annotations

import math
import time

import numpy as np

from harps.core.domain.dynamics import MODE, ROAD, TARGET_X, TARGET_Y
from harps.core.domain.model import HarpsModel, target_moments
from harps.core.domain.scenario import Area
from harps.core.domain.target_filter import TargetFilter
from harps.core.mission.events import BeliefGrid, BeliefSummary
from harps.core.mission.flight_cursor import ObservedSecond
from harps.core.pomdp.belief import ParticleBelief, UpdateReport


class BeliefTracker:
    """The belief, its filter and its reports."""

    def __init__(self, belief: ParticleBelief, rng: np.random.Generator, area: Area, grid_cells: int) -> None:
        self.belief = belief
        self.rng = rng
        self.filter = TargetFilter()
        self.area = area
        self.grid_cells = int(grid_cells)
        self.second_s: list[float] = []
        """Wall-clock seconds of each per-second update (for ``harps bench``)."""

    def second(self, model: HarpsModel, second: ObservedSecond, *, survived: bool) -> BeliefSummary:
        """One simulated second of a flight: the targets move and the reading is fused."""
        t0 = time.perf_counter()
        self.belief, report = self.filter.observe_second(
            model, self.belief, second.dt, second.t, second.pose, second.reading, self.rng, survived=survived
        )
        self.second_s.append(time.perf_counter() - t0)
        return self.summary(second.t, "second", report)

    def arrive(self, model: HarpsModel, node: int) -> None:
        """The drone reached ``node``."""
        self.belief = self.filter.arrive(model, self.belief, node)

    def answer(
        self, model: HarpsModel, t: float, question: int, answer: int, asked: np.ndarray | None = None
    ) -> BeliefSummary:
        """The operator's Yes or No to ``question``, about the particles ``asked`` when it was
        asked (see :meth:`TargetFilter.fuse_answer`)."""
        self.belief, report = self.filter.fuse_answer(model, self.belief, question, answer, self.rng, asked)
        return self.summary(t, "answer", report)

    def statement(self, model: HarpsModel, t: float, question: int, holds: bool, hedged: bool) -> BeliefSummary:
        """A statement that ``question``'s relation holds (or not)."""
        self.belief, report = self.filter.fuse_statement(model, self.belief, question, holds, hedged, self.rng)
        return self.summary(t, "statement", report)

    def summary(self, t: float, update: str, report: UpdateReport | None) -> BeliefSummary:
        """The belief's position mean and covariance, spread, ESS (after, and before any resampling)
        and P(road), after ``update``."""
        b = self.belief
        mean, cov = target_moments(b)
        p_road = min(1.0, float(b.weights[b.states[:, MODE] == ROAD].sum()))  # the sum may round above 1
        return BeliefSummary(
            t,
            float(mean[0]),
            float(mean[1]),
            float(cov[0, 0]),
            float(cov[0, 1]),
            float(cov[1, 1]),
            float(math.sqrt(max(cov[0, 0] + cov[1, 1], 0.0))),
            b.ess(),
            b.ess() if report is None else float(report.ess),
            p_road,
            update,
            0 if report is None else int(report.reinvigorated),
            False if report is None else bool(report.observation_discarded),
            False if report is None else bool(report.collapsed),
        )

    def grid(self, t: float) -> BeliefGrid:
        """The belief as a ``grid_cells`` x ``grid_cells`` heatmap of the area."""
        n, area = self.grid_cells, self.area
        hist, _, _ = np.histogram2d(
            self.belief.states[:, TARGET_X],
            self.belief.states[:, TARGET_Y],
            bins=n,
            range=[[0.0, area.width], [0.0, area.height]],
            weights=self.belief.weights,
        )
        return BeliefGrid(t, n, n, float(area.width / n), [float(v) for v in hist.T.ravel()])
