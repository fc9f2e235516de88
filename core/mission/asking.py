"""The life of a question to the operator: asked with a decision, open for a set window.

The robot asks at most one question at a time. A question stays open for the scenario's
``questions.answer_window_s`` simulated seconds, across the actions that follow, and the robot
asks nothing else meanwhile. A simulated operator's reply is drawn when the question is asked
and arrives after its latency; a person's arrives when they type it. An answer is about the
target at the moment of asking: the desk keeps the particles as they were then, and the filter
judges each particle where its ancestor stood.

How a question ends (the :data:`OUTCOMES`): answered ``yes`` or ``no``; ``dont_know``, the
operator said so; ``no_answer``, the window closed first; ``unavailable``, the simulated operator
was not there to answer (a person at the console is never known to be unavailable: their silence
is ``no_answer``); or cut off while still open (the :data:`CLOSED_OUTCOMES`):
``closed_by_capture`` and ``closed_by_timeout``, the trial ended (the target captured, the flight
time up), ``closed_by_stop``, the trial was stopped (a quit, a signal), ``closed_by_removal``, the
operator removed the sketch it is about. Only Yes and No carry information; the others are logged
and fused as Null.

The planner's model reads an answer as part of the observation of the action that asked it. The
desk gives an action's observation a Yes or No only when it came during that very action; a
later answer (during a later action, or between two) is fused into the belief when it comes,
and the session drops any plan forecast without it (see :meth:`QuestionDesk.close`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from harps.core.domain.sensors import NO, NULL, YES

Outcome = Literal[
    "yes",
    "no",
    "dont_know",
    "no_answer",
    "unavailable",
    "closed_by_capture",
    "closed_by_timeout",
    "closed_by_stop",
    "closed_by_removal",
]
OUTCOMES: tuple[Outcome, ...] = get_args(Outcome)
"""How a question can end, in the order tables list them."""
CLOSED_OUTCOMES: tuple[Outcome, ...] = ("closed_by_capture", "closed_by_timeout", "closed_by_stop", "closed_by_removal")
"""Endings that cut a question off while its window was open: they say nothing of whether the
operator would have answered, so availability leaves them out."""
OUTCOME_PHRASES: dict[str, str] = {
    "yes": "yes",
    "no": "no",
    "dont_know": "don't know",
    "no_answer": "no answer in time",
    "unavailable": "operator unavailable",
    "closed_by_capture": "closed: target captured",
    "closed_by_timeout": "closed: flight time up",
    "closed_by_stop": "closed: trial stopped",
    "closed_by_removal": "closed: sketch removed",
}
"""How the console, replay and reports say each outcome."""


def outcome_phrase(outcome: str) -> str:
    """How to say ``outcome`` to a person (an unknown one, from a foreign log, as it is)."""
    return OUTCOME_PHRASES.get(outcome, outcome)


OUTCOME_CODES: dict[Outcome, int] = {o: YES if o == "yes" else NO if o == "no" else NULL for o in OUTCOMES}
"""The answer code each outcome gives the filter and the planner's observation (Null but for Yes and No)."""


@dataclass
class PendingQuestion:
    """A question waiting for its answer."""

    question_id: int
    """Its id in the codebook's questions."""
    text: str
    """As the operator reads it."""
    asked_t: float = 0.0
    """Simulated time it was asked."""
    decision: int = -1
    """The index of the decision that asked it."""
    expires_t: float = math.inf
    """Simulated time its window closes (set by :meth:`QuestionDesk.ask`)."""
    asked_states: np.ndarray | None = None
    """The belief's particles when it was asked (the belief was tagged then)."""
    truth: float = math.nan
    """The question's relation model at the true target when it was asked (for the accuracy metrics)."""
    label_truths: list[float] = field(default_factory=list)
    """The relation models of its sketch at the true target when it was asked ([] without a sketch)."""
    target: tuple[float, float] = (math.nan, math.nan)
    """The true target when it was asked."""
    reply: Outcome | None = None
    """The simulated operator's reply, drawn when asked (None for a person)."""
    due_t: float = math.inf
    """When the simulated reply arrives (infinite when it never does)."""


class QuestionDesk:
    """The open question (if any) and the answer part of the current action's observation."""

    def __init__(self, window_s: float) -> None:
        self.window_s = float(window_s)
        self.pending: PendingQuestion | None = None
        self.answer_code = NULL
        """The answer the current action's observation carries: Null unless a Yes or No came during it."""

    def start_action(self) -> None:
        """A new action starts: the last action's answer is forgotten (an open question stays open)."""
        self.answer_code = NULL

    def ask(self, t: float, question: PendingQuestion) -> PendingQuestion:
        """Open ``question`` at ``t`` (its window set from ``t``); ValueError when one is open already."""
        if self.pending is not None:
            raise ValueError("a question is open already")
        question.asked_t, question.expires_t = float(t), float(t) + self.window_s
        self.pending = question
        return question

    def schedule(self, reply: Outcome, latency_s: float) -> None:
        """The simulated operator gives ``reply`` after ``latency_s`` (at least a second); an
        ``unavailable`` reply never arrives, and one due after the window is no answer."""
        p = self.pending
        if p is None:
            return
        p.reply = reply
        p.due_t = math.inf if reply == "unavailable" else p.asked_t + max(latency_s, 1.0)

    def due(self, t: float) -> Outcome | None:
        """How the open question ends by time ``t``, if it does: the simulated reply once it has
        arrived, or, once the window has closed, ``unavailable`` (a simulated operator who was not
        there) or ``no_answer``."""
        p = self.pending
        if p is None:
            return None
        if p.reply is not None and t >= p.due_t and p.due_t <= p.expires_t:
            return p.reply
        if t >= p.expires_t:
            return "unavailable" if p.reply == "unavailable" else "no_answer"
        return None

    def close(self, outcome: Outcome, during_its_action: bool) -> PendingQuestion:
        """The open question ends with ``outcome``. A Yes or No joins the current action's
        observation only ``during_its_action`` (the action that asked it is under way)."""
        p = self.pending
        if p is None:
            raise ValueError("no question is pending")
        self.pending = None
        code = OUTCOME_CODES[outcome]
        if code != NULL and during_its_action:
            self.answer_code = code
        return p
