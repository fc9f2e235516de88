"""Hand-made session logs for the analysis tests, written with the real recorder.

``write_trial`` is one short captured trial whose every answer, statement and sketch is chosen so
the expected metrics can be worked out by hand (the tests do so, next to their assertions).
``write_long`` is a plain trial of many simulated seconds, for cut files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harps.core.mission.events import (
    AnswerGiven,
    BeliefGrid,
    BeliefSummary,
    Decision,
    DroneState,
    Event,
    QuestionAsked,
    SketchAdded,
    StatementMade,
    TrialEnded,
    TrialStarted,
    Truth,
)
from harps.core.mission.recording import Recorder

START_NS = 1_700_000_000_000_000_000
METADATA: dict[str, Any] = {
    "scenario": "default",
    "scenario_name": "valley",
    "seed": "7",
    "mode": "both",
    "human": "sim",
    "planner": "predictive",
    "config": {"simulations": 100, "grid_cells": 2},
    "versions": {"python": "3"},
    "start_ns": str(START_NS),
}

POND = [0.0, 0.0, 100.0, 0.0, 100.0, 100.0, 0.0, 100.0]
"""A 100 m square: centroid (50, 50), area 10,000 m2, so Near reaches 50 m out."""
BARN = [200.0, 200.0, 300.0, 200.0, 300.0, 300.0, 200.0, 300.0]
"""Another 100 m square, centroid (250, 250)."""
CAPTURE_T = 42


def _q(t: float, qid: int, text: str, decision: int) -> QuestionAsked:
    return QuestionAsked(t, qid, text, decision, t + 15.0)


def trial_events(end: TrialEnded | None = None) -> list[Event]:
    """The hand-made captured trial (see the tests for what each observation contributes)."""
    events: list[Event] = [
        TrialStarted(0.0, "both", "predictive", 7, "default", "sim", 20, "pomcp"),
        SketchAdded(0.0, "Pond", POND * 2, POND, POND, None, 1, "sim"),
        Decision(
            0.0,
            0,
            0,
            1,
            2,
            "Is the target North of Pond?",
            "search",
            100,
            0.01,
            4,
            2.5,
            ["fly to 1: 2.5 (60)"],
            [2, 3],
            1,
            100,
        ),
        BeliefGrid(0.0, 2, 2, 500.0, [0.1, 0.2, 0.3, 0.4]),
    ]
    observations: dict[int, list[Event]] = {
        1: [_q(1.0, 2, "Is the target North of Pond?", 0)],
        3: [
            AnswerGiven(
                3.0,
                2,
                "Is the target North of Pond?",
                "yes",
                2.0,
                "north",
                "Pond",
                0.6,
                [0.1, 0.3, 0.6, 0.0, 0.2, 0.1],
                50.0,
                150.0,
            )
        ],
        5: [_q(5.0, 1, "Is the target inside Pond?", 0)],
        8: [
            AnswerGiven(
                8.0,
                1,
                "Is the target inside Pond?",
                "no",
                3.0,
                "inside",
                "Pond",
                0.2,
                [0.2, 0.5, 0.4, 0.1, 0.3, 0.0],
                150.0,
                50.0,
            )
        ],
        10: [SketchAdded(10.0, "Barn", BARN, BARN, BARN, 0.5, 2, "operator")],
        12: [
            StatementMade(
                12.0,
                "The target is probably near Pond",
                "near",
                "Pond",
                False,
                True,
                "sim",
                0.5,
                [0.0, 0.5, 0.1, 0.0, 0.8, 0.0],
                140.0,
                50.0,
                0.5,
            )
        ],
        15: [
            StatementMade(
                15.0,
                "The target is not East of Barn",
                "east",
                "Barn",
                True,
                False,
                "sim",
                0.7,
                [0.0, 0.1, 0.1, 0.2, 0.7, 0.05],
                140.0,
                50.0,
                0.5,
            )
        ],
        18: [
            StatementMade(
                18.0, "The target is on a road", "road", "", False, False, "operator", 1.0, [], 140.0, 50.0, 0.5
            )
        ],
        20: [
            Decision(
                20.0,
                1,
                1,
                2,
                0,
                "Is the target on a road?",
                "predicted",
                100,
                0.01,
                3,
                4.0,
                ["fly to 2: 4.0 (50)"],
                [0, 1],
                2,
                400,
            ),
            BeliefGrid(20.0, 2, 2, 500.0, [0.4, 0.3, 0.2, 0.1]),
        ],
        21: [_q(21.0, 0, "Is the target on a road?", 1)],
        23: [AnswerGiven(23.0, 0, "Is the target on a road?", "no_answer", 2.0, "road", "", 0.0, [], 140.0, 50.0)],
        25: [_q(25.0, 0, "Is the target on a road?", 1)],
        30: [AnswerGiven(30.0, 0, "Is the target on a road?", "yes", 5.0, "road", "", 0.0, [], 140.0, 50.0)],
        35: [
            StatementMade(
                35.0,
                "The target is West of Ghost",
                "west",
                "Ghost",
                False,
                False,
                "operator",
                0.4,
                [0.1, 0.2, 0.3, 0.4, 0.5, 0.8],
                140.0,
                50.0,
                0.5,
            )
        ],
    }
    for t in range(1, CAPTURE_T + 1):
        # ints on purpose for x, y: the frames must still hold floats (the schema says number)
        events.append(DroneState(float(t), 10 * t, 5 * t, 63.4, 15.0, 1 if t < 20 else 2, 0, 600.0 - t))
        events.append(Truth(float(t), 140.0, 50.0 + t, "road", 2 if t == CAPTURE_T else 0))
        events.append(
            BeliefSummary(
                float(t), 100.0, 80.0, 400.0, 0.0, 500.0, 300.0 / t, 900.0, 900.0, 0.5, "second", 0, False, False
            )
        )
        events.extend(observations.get(t, []))
    events.append(end or TrialEnded(float(CAPTURE_T), "capture", True, float(CAPTURE_T), 2, 4, 3, 4, 2))
    return events


def write_events(
    path: Path, events: list[Event], metadata: dict[str, Any] | None = None, chunk_size: int = 16 * 1024
) -> Path:
    """``events`` through a closed recorder into ``path``."""
    with Recorder(path, METADATA if metadata is None else metadata, START_NS, chunk_size=chunk_size) as rec:
        for event in events:
            rec.write(event)
    return path


def write_trial(path: Path, end: TrialEnded | None = None, metadata: dict[str, Any] | None = None) -> Path:
    """The hand-made trial as a complete log."""
    return write_events(path, trial_events(end), metadata)


def long_events(seconds: int) -> list[Event]:
    """A trial of ``seconds`` simulated seconds: drone, truth and belief every second, then a timeout."""
    events: list[Event] = [TrialStarted(0.0, "robot", "blind", 3, "default", "none", 20, "pomcp")]
    for t in range(1, seconds + 1):
        events.append(DroneState(float(t), 2.0 * t, 300.0, 90.0, 15.0, 1, 0, 600.0 - t))
        events.append(Truth(float(t), 500.0, 2.0 * t, "foot", 0))
        events.append(
            BeliefSummary(float(t), 400.0, 400.0, 900.0, 1.0, 900.0, 42.4, 800.0, 800.0, 0.3, "second", 0, False, False)
        )
    events.append(TrialEnded(float(seconds), "timeout", False, None, 0, 0, 0, 0, 0))
    return events
