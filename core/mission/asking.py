"""The life of a question to the operator: asked with a decision, answered or not by the end of its action.

The robot asks at most one question per action. A simulated operator's answer is drawn when the
question is asked and arrives after its latency; a person's arrives when they type it. A
question still open when its action ends is closed as no answer (Null).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harps.core.domain.sensors import NULL


@dataclass
class PendingQuestion:
    """A question waiting for its answer."""

    question_id: int
    """Its id in the codebook's questions."""
    text: str
    """As the operator reads it."""
    asked_t: float
    """Simulated time it was asked."""
    answer: int | None = None
    """The simulated operator's answer, drawn when asked (None for a person)."""
    due_t: float = math.inf
    """When the simulated answer arrives."""


class QuestionDesk:
    """The question under way (if any) and the answer part of the action's observation."""

    def __init__(self) -> None:
        self.pending: PendingQuestion | None = None
        self.answer_code = NULL
        """The answer the action's observation carries: Null unless a Yes or No came."""

    def start_action(self, t: float, question_id: int | None = None, text: str = "") -> None:
        """A new action starts at ``t``, asking ``question_id`` or nothing; the last action's answer is forgotten."""
        self.answer_code = NULL
        if question_id is not None:
            self.pending = PendingQuestion(int(question_id), text, float(t))

    def schedule(self, answer: int, latency_s: float, action_end: float) -> None:
        """The simulated operator will give ``answer`` after ``latency_s`` (at least a second, within the action)."""
        p = self.pending
        if p is None:
            return
        p.answer = int(answer)
        p.due_t = min(p.asked_t + max(latency_s, 1.0), action_end) if answer != NULL else math.inf

    def due(self, t: float) -> int | None:
        """The simulated answer that arrives by time ``t``, if one does."""
        p = self.pending
        if p is not None and p.answer is not None and t >= p.due_t:
            return p.answer
        return None

    def close(self, answer: int) -> PendingQuestion:
        """The pending question gets ``answer`` (Yes, No or Null) and is closed."""
        p = self.pending
        if p is None:
            raise ValueError("no question is pending")
        self.pending = None
        self.answer_code = int(answer)
        return p
