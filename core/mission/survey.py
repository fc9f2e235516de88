"""The end-of-trial questionnaires the paper's operators filled in: RTLX workload and MDMT trust.

RTLX (raw NASA-TLX): six dimensions rated 0-7, higher = more workload; Performance runs from
0 "perfect" to 7 "failure" so that it points the same way. Its score is the mean of the six.
MDMT (Multi-Dimensional Measure of Trust), the Reliable and Capable factors the paper used: four
items each, 0 "not at all" to 7 "very", or "not applicable"; a factor's score is the mean of its
answered items, and the paper's capacity trust the mean of all answered MDMT items.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from harps.core.errors import HarpsError


class RatingError(HarpsError):
    """A typed rating that is not one: the message says what to type."""


SCALE_MAX = 7
"""Every item is rated 0..SCALE_MAX."""


@dataclass(frozen=True)
class SurveyItem:
    """One questionnaire item."""

    instrument: str
    """"rtlx" or "mdmt"."""
    scale: str
    """The RTLX dimension, or the MDMT factor."""
    text: str
    """What the operator is asked."""
    low: str
    """What 0 means."""
    high: str
    """What 7 means."""
    allows_na: bool = False
    """MDMT items may be answered "not applicable"."""


RTLX_ITEMS: tuple[SurveyItem, ...] = (
    SurveyItem("rtlx", "mental", "Mental demand: how mentally demanding was the task?", "very low", "very high"),
    SurveyItem("rtlx", "physical", "Physical demand: how physically demanding was the task?", "very low", "very high"),
    SurveyItem("rtlx", "temporal", "Temporal demand: how hurried or rushed was the pace?", "very low", "very high"),
    SurveyItem(
        "rtlx",
        "performance",
        "Performance: how successful were you in what you were asked to do?",
        "perfect",
        "failure",
    ),
    SurveyItem(
        "rtlx",
        "effort",
        "Effort: how hard did you have to work for your level of performance?",
        "very low",
        "very high",
    ),
    SurveyItem(
        "rtlx",
        "frustration",
        "Frustration: how insecure, discouraged, irritated or stressed were you?",
        "very low",
        "very high",
    ),
)
MDMT_ITEMS: tuple[SurveyItem, ...] = tuple(
    SurveyItem("mdmt", factor, f"How {word} was the robot?", "not at all", "very", allows_na=True)
    for factor, words in (
        ("reliable", ("reliable", "predictable", "dependable", "consistent")),
        ("capable", ("capable", "skilled", "competent", "meticulous")),
    )
    for word in words
)
SURVEY_ITEMS: tuple[SurveyItem, ...] = RTLX_ITEMS + MDMT_ITEMS
"""Every item, in the order the console asks them."""


def parse_rating(text: str, item: SurveyItem) -> float | None:
    """A typed rating: 0..7, or "na" where allowed (-> None); :class:`RatingError` with what to type."""
    word = text.strip().casefold()
    if item.allows_na and word in ("na", "n/a", "not applicable", "-"):
        return None
    allowed = f"a whole number from 0 ({item.low}) to {SCALE_MAX} ({item.high})" + (
        ", or na if it does not apply" if item.allows_na else ""
    )
    if not (word.isascii() and word.isdecimal() and 0 <= int(word) <= SCALE_MAX):
        raise RatingError(f"{item.text} Answer {allowed}; got {text.strip()!r}")
    return float(int(word))


def score_values(rows: Iterable[tuple[str, str, float | None]]) -> dict[str, float]:
    """Scores from (instrument, scale, value) rows, as logged on ``/harps/survey``.

    ``rtlx``: the mean of the RTLX ratings; ``mdmt_reliable`` and ``mdmt_capable``: the mean of
    each factor's answered items; ``mdmt_trust``: the paper's capacity trust, the mean of all
    answered MDMT items. NaN where nothing was answered.
    """

    def mean(values: list[float]) -> float:
        return sum(values) / len(values) if values else math.nan

    answered = [
        (instrument, scale, float(v))
        for instrument, scale, v in rows
        if v is not None and not (isinstance(v, float) and math.isnan(v))
    ]
    out = {"rtlx": mean([v for i, _, v in answered if i == "rtlx"])}
    for factor in ("reliable", "capable"):
        out[f"mdmt_{factor}"] = mean([v for i, sc, v in answered if i == "mdmt" and sc == factor])
    out["mdmt_trust"] = mean([v for i, _, v in answered if i == "mdmt"])
    return out


def scores(answers: list[tuple[SurveyItem, float | None]]) -> dict[str, float]:
    """:func:`score_values` of the questionnaire's answers (None = not applicable)."""
    return score_values((item.instrument, item.scale, value) for item, value in answers)
