"""Text that tries to act on the terminal it is shown on, for the tests of everything that shows data.

:data:`HOSTILE` goes where a log, a file name, a scenario or the operator supplies text; the
tests read what reached the terminal (or stdout) and check with :func:`injected` that none of
its sequences got through whole, and that its visible form (:data:`SHOWN`) did. The checks name
the injected payloads rather than ESC in general: Textual writes escape sequences of its own.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from harps.core.mission.events import AnswerGiven, Event, QuestionAsked, SketchAdded, StatementMade
from tests.support.session_logs import METADATA, trial_events, write_events

HOSTILE = (
    "\x1b]0;pwned\x07"  # OSC 0: set the window title
    "\x1b[2Jwiped"  # CSI 2J: clear the screen
    "\x1b]52;c;cHduZWQ=\x07"  # OSC 52: write the clipboard
    "\x1b]8;;https:evil\x1b\\link\x1b]8;;\x1b\\"  # OSC 8: a hyperlink
    "\x9b31mred"  # the C1 CSI: a one-byte ESC [
    "\u202eright-to-left"  # a bidi override: what follows reads backwards
    "[bold]B[/]"  # Rich markup: must show as typed
)
FILE_TEXT = HOSTILE.replace("/", "_")
""":data:`HOSTILE` as it can be part of a file name."""
INJECTED = (
    b"\x1b]0;pwned",
    b"pwned\x07",
    b"\x1b[2Jwiped",
    b"\x1b]52;",
    b"\x1b]8;;https:evil",
    b"\xc2\x9b",  # U+009B in UTF-8
    b"\xe2\x80\xae",  # U+202E in UTF-8
)
SHOWN = "␛]0;pwned"
"""The start of :data:`HOSTILE` as it must be shown."""


def injected(output: bytes) -> list[bytes]:
    """The sequences of :data:`HOSTILE` found whole in ``output``: empty when none got through."""
    return [sequence for sequence in INJECTED if sequence in output]


def _spoilt(event: Event, text: str) -> Event:
    if isinstance(event, SketchAdded) and event.label == "Pond":
        return dataclasses.replace(event, label=f"Pond{text}")
    if isinstance(event, StatementMade | QuestionAsked | AnswerGiven):
        return dataclasses.replace(event, text=f"{event.text}{text}")
    return event


def hostile_trial(path: Path, text: str = HOSTILE) -> Path:
    """The hand-made trial of :mod:`tests.support.session_logs` at ``path`` with ``text`` after its sketch
    label Pond, every statement, question and answer, and the metadata's mode, planner and scenario
    (a scenario no file has: the map falls back and says why, quoting the name)."""
    metadata = {**METADATA, **{key: f"{METADATA[key]}{text}" for key in ("mode", "planner", "scenario")}}
    return write_events(path, [_spoilt(e, text) for e in trial_events()], metadata)
