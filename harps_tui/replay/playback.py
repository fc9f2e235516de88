"""A logged session as a function of time, for replay: what the screen shows at any second.

:class:`Recording` loads a session log once (:func:`analysis.load_session`, cut files included)
and answers "what was true at t": the drone, the truth, the robot's belief summary and heatmap,
the last decision, the sketches, the question waiting for an answer, and the history of
questions, answers and statements with how accurate each was. It also lists the moments worth
jumping to. No UI here; :mod:`harps.replay.app` draws it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harps.analysis.session_log import load_session
from harps.core.domain.scenario import Scenario, load_scenario
from harps.core.errors import HarpsError
from harps.core.mission.asking import outcome_phrase

EVENT_KINDS = ("answer", "sketch", "statement", "question", "detection", "capture", "end")
"""Kinds of moment the replay can jump to, in the order they are taken within one second: a
question's window can close in the second the next question is asked, and a sketch comes
before statements about it."""


@dataclass(frozen=True)
class Moment:
    """A moment worth jumping to."""

    t: float
    kind: str
    """One of :data:`EVENT_KINDS`."""
    text: str


@dataclass(frozen=True)
class HistoryLine:
    """A question, answer or statement, with how right it was."""

    t: float
    kind: str
    """question, answer or statement."""
    text: str
    accuracy: float | None
    """For answers and statements: the probability the relation model gives what was said at
    the true target (1 = certainly right); None for questions and Null answers."""


def _upto(frame: pd.DataFrame, t: float) -> pd.DataFrame:
    return frame.loc[: t + 1e-9] if len(frame) else frame


def _last(frame: pd.DataFrame, t: float) -> pd.Series | None:
    part = _upto(frame, t)
    return None if part.empty else part.iloc[-1]


class Recording:
    """A session log for replay."""

    def __init__(
        self, path: str | Path, frames: dict[str, pd.DataFrame] | None = None, scenario: Scenario | None = None
    ) -> None:
        self.path = Path(path)
        self.frames = frames if frames is not None else load_session(self.path)
        info = self.frames["session"].iloc[0]
        self.info: dict[str, Any] = info.to_dict()
        self.cut: bool = bool(info["cut"])
        self.cut_reason: str = str(info["cut_reason"] or "")
        self.scenario_problem = ""
        """Why the map is not the log's own scenario ("" when it is)."""
        self.scenario: Scenario = scenario or self._scenario()
        last = info["last_t"]
        self.duration: float = 0.0 if last is None or (isinstance(last, float) and math.isnan(last)) else float(last)
        self.moments: list[Moment] = self._moments()
        self.history: list[HistoryLine] = self._history()

    def _scenario(self) -> Scenario:
        name = self.info.get("scenario")
        if not isinstance(name, str) or not name:
            self.scenario_problem = "the log does not name its scenario (cut before its metadata?)"
            return load_scenario("default")
        try:
            return load_scenario(name)
        except (HarpsError, OSError) as exc:
            self.scenario_problem = f"its scenario {name!r} cannot be loaded ({exc}); give it with --scenario"
            return load_scenario("default")

    @property
    def start_node(self) -> int:
        """The drone's start: logged at the trial's start (older logs: the scenario's fixed start, or 0)."""
        start = self.frames.get("harps/trial/start")
        if start is not None and len(start) and "start_node" in start and not pd.isna(start["start_node"].iloc[0]):
            return int(start["start_node"].iloc[0])
        return int(self.scenario.drone.start_node or 0)

    def node(self, index: Any) -> tuple[float, float] | None:
        """The map position of road node ``index``, or None when the map has no such node."""
        nodes = self.scenario.roads.nodes
        try:
            i = int(index)
        except (TypeError, ValueError):
            return None
        if not 0 <= i < len(nodes):
            return None
        x, y = nodes[i]
        return x, y

    # -- the timeline --------------------------------------------------------------------------

    def _moments(self) -> list[Moment]:
        f = self.frames
        out = [Moment(t, "question", f"robot asks: {row.text}") for t, row in f["harps/question"].iterrows()]
        out += [Moment(t, "answer", f"answer: {outcome_phrase(row.answer)}") for t, row in f["harps/answer"].iterrows()]
        out += [Moment(t, "statement", f"{row.source} said: {row.text}") for t, row in f["harps/statement"].iterrows()]
        out += [Moment(t, "sketch", f"sketch {row.label}") for t, row in f["harps/sketch"].iterrows()]
        drone = f["harps/drone"]
        if len(drone):
            seen = drone["reading"] >= 1
            starts = seen & ~seen.shift(1, fill_value=False)
            out += [
                Moment(t, "detection", "the drone's sensor sees the target")
                for t in drone.index[starts & (drone["reading"] == 1)]
            ]
        for t, row in f["harps/trial/end"].iterrows():
            out.append(
                Moment(
                    t,
                    "capture" if row.captured else "end",
                    f"target captured at {t:.0f} s" if row.captured else f"trial ended ({row.reason})",
                )
            )
        return sorted(out, key=lambda m: (m.t, EVENT_KINDS.index(m.kind)))

    def next_moment(self, t: float, current: int | None = None) -> int | None:
        """Index of the moment after the one at ``current`` (when the playhead is still on it), else
        of the first moment after ``t`` (at or after it at the very start); None when none is left.

        Moving by index reaches every moment, several in one second included.
        """
        if current is not None and 0 <= current < len(self.moments) and abs(self.moments[current].t - t) < 1e-6:
            return current + 1 if current + 1 < len(self.moments) else None
        start = t <= 1e-9
        return next((i for i, m in enumerate(self.moments) if m.t > t + 1e-6 or (start and m.t >= 0)), None)

    def previous_moment(self, t: float, current: int | None = None) -> int | None:
        """Index of the moment before the one at ``current``, else of the last moment before ``t``."""
        if current is not None and 0 <= current < len(self.moments) and abs(self.moments[current].t - t) < 1e-6:
            return current - 1 if current > 0 else None
        return next((i for i in range(len(self.moments) - 1, -1, -1) if self.moments[i].t < t - 1e-6), None)

    def _history(self) -> list[HistoryLine]:
        f = self.frames
        out = [HistoryLine(t, "question", row.text, None) for t, row in f["harps/question"].iterrows()]
        for t, row in f["harps/answer"].iterrows():
            p = float(row.truth_probability)
            accuracy = {"yes": p, "no": 1.0 - p}.get(row.answer)
            out.append(HistoryLine(t, "answer", f"{outcome_phrase(row.answer)} to: {row.text}", accuracy))
        for t, row in f["harps/statement"].iterrows():
            p = float(row.truth_probability)
            out.append(HistoryLine(t, "statement", f"{row.source}: {row.text}", 1.0 - p if row.negated else p))
        return sorted(out, key=lambda h: (h.t, h.kind == "question"))

    # -- state at a time -----------------------------------------------------------------------

    def drone(self, t: float) -> pd.Series | None:
        return _last(self.frames["harps/drone"], t)

    def truth(self, t: float) -> pd.Series | None:
        return _last(self.frames["harps/truth"], t)

    def belief(self, t: float) -> pd.Series | None:
        return _last(self.frames["harps/belief"], t)

    def decision(self, t: float) -> pd.Series | None:
        return _last(self.frames["harps/decision"], t)

    def grid(self, t: float) -> tuple[np.ndarray, float] | None:
        """The belief heatmap of the last decision: ((rows, columns) probabilities, cell metres)."""
        row = _last(self.frames["belief/grid"], t)
        return None if row is None else (np.asarray(row["probabilities"], dtype=float), float(row["cell_m"]))

    def trail(self, t: float) -> list[tuple[float, float]]:
        d = _upto(self.frames["harps/drone"], t)
        return list(zip(d["x"].astype(float), d["y"].astype(float), strict=False))

    def target_path(self, t: float) -> list[tuple[float, float]]:
        truth = _upto(self.frames["harps/truth"], t)
        return list(zip(truth["target_x"].astype(float), truth["target_y"].astype(float), strict=False))

    def sketches(self, t: float) -> list[tuple[str, np.ndarray]]:
        s = _upto(self.frames["harps/sketch"], t)
        return [(str(row.label), np.asarray(row.vertices, dtype=float).reshape(-1, 2)) for _, row in s.iterrows()]

    def pending_question(self, t: float) -> str | None:
        """The question asked and not yet answered (or timed out) at ``t``.

        Every asking gets exactly one answer (no_answer when none came), so the last question waits
        while it has been asked more often than answered; counting, rather than comparing times,
        stays right when a question times out in the very second it is asked again.
        """
        asked = _last(self.frames["harps/question"], t)
        if asked is None:
            return None
        qid = asked["question_id"]
        askings = int((_upto(self.frames["harps/question"], t)["question_id"] == qid).sum())
        answers = int((_upto(self.frames["harps/answer"], t)["question_id"] == qid).sum())
        return str(asked["text"]) if askings > answers else None

    def history_until(self, t: float) -> list[HistoryLine]:
        return [h for h in self.history if h.t <= t + 1e-9]
