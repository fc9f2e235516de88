"""The console's command language: one typed line -> one command, or a :class:`CommandError`.

Everything the operator can do is a line of text (map shortcuts are turned into the same
lines), so the live console, ``harps script`` and the tests share one parser:

=====================================================  ==========================================
``sketch LABEL x,y x,y x,y ... [slow|fast|impassable|speed=F]``  a sketch from its vertices
``v X Y`` (or ``v X,Y``)                                add a vertex to the sketch being drawn
``done LABEL [slow|fast|impassable|speed=F]``           finish it under that label
``undo`` / ``cancel``                                   drop the last vertex / the whole draft
``remove LABEL``                                        stop the robot asking about a sketch
``target is [not] [probably] <relation> <label>``       a statement (also ``target is on the road``,
                                                        ``seen by cam N``, ``near X,Y``)
``y`` / ``n`` / ``d``                                   answer the robot's question (d = don't know)
``cam N``                                               camera N (0 = the drone's own)
``pause`` / ``resume`` / ``speed X``                    the simulation clock
``heatmap``                                             show or hide the belief on the map
``legend``                                              what the map's glyphs and colours mean
``help`` / ``quit``                                     the help screen / end the session
=====================================================  ==========================================

Parsing needs only the codebook's labels (for statements) and never touches the session.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from typing import Literal

from harps.core.domain.codebook import check_label, parse_speed
from harps.core.domain.sensors import NO, NULL, YES
from harps.core.domain.statements import Statement, parse_statement
from harps.core.errors import HarpsError, SketchError, StatementError
from harps.core.mission.pacing import MAX_SPEED


class CommandError(HarpsError):
    """A line that is not a command; the message says what was expected."""


@dataclass(frozen=True)
class SketchCommand:
    """A whole sketch in one line."""

    label: str
    points: tuple[tuple[float, float], ...]
    speed_factor: float | None


@dataclass(frozen=True)
class VertexCommand:
    """Add one vertex to the draft sketch."""

    x: float
    y: float


@dataclass(frozen=True)
class DoneCommand:
    """Finish the draft sketch."""

    label: str
    speed_factor: float | None


@dataclass(frozen=True)
class UndoCommand:
    """Drop the draft's last vertex."""


@dataclass(frozen=True)
class CancelCommand:
    """Drop the draft."""


@dataclass(frozen=True)
class RemoveCommand:
    """Take a sketch out of the robot's questions (it stays on the map and in statements)."""

    label: str


@dataclass(frozen=True)
class StatementCommand:
    """A statement about the target."""

    statement: Statement


@dataclass(frozen=True)
class AnswerCommand:
    """An answer to the pending question (YES, NO or NULL)."""

    answer: int


@dataclass(frozen=True)
class CameraCommand:
    """Show camera ``index`` (0 = the drone's)."""

    index: int


@dataclass(frozen=True)
class ClockCommand:
    """pause, resume, or a new speed."""

    action: str
    """"pause", "resume", "toggle" (pause if running, else resume: the map's p key) or "speed"."""
    speed: float = 1.0


@dataclass(frozen=True)
class ViewCommand:
    """Console-only actions: "heatmap", "help", "quit"."""

    action: str


Command = (
    SketchCommand
    | VertexCommand
    | DoneCommand
    | UndoCommand
    | CancelCommand
    | RemoveCommand
    | StatementCommand
    | AnswerCommand
    | CameraCommand
    | ClockCommand
    | ViewCommand
)

ANSWER_WORDS: dict[str, int] = {
    "y": YES,
    "yes": YES,
    "n": NO,
    "no": NO,
    "d": NULL,
    "dk": NULL,
    "don't know": NULL,
    "dont know": NULL,
}
VERBS = (
    "sketch",
    "v",
    "done",
    "undo",
    "cancel",
    "remove",
    "target is",
    "y",
    "n",
    "d",
    "cam",
    "pause",
    "resume",
    "toggle",
    "speed",
    "heatmap",
    "legend",
    "help",
    "quit",
)
"""First words of the commands, for completion and for "did you mean"."""
_NUMBER = r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
"""A number as every command writes it: decimal, with an optional exponent (no inf, nan or 1_000).
Each digit can belong to one part only, so a failed match costs linear time, not quadratic."""
MAX_COMMAND_LENGTH = 4000
"""Longest command line accepted, in characters (a 300-vertex sketch fits)."""
_POINT = re.compile(rf"^\(?({_NUMBER})\s*,\s*({_NUMBER})\)?$")
SKETCH_EXAMPLE = "sketch Pond 120,340 180,360 200,300 [slow|fast|impassable|speed=0.5]"


def _number(word: str, what: str) -> float:
    if re.fullmatch(_NUMBER, word) is None:
        raise CommandError(f"{what}: expected a number, got {word!r}")
    value = float(word)
    if not math.isfinite(value):
        raise CommandError(f"{what}: expected a finite number, got {word!r}")
    return value


def _label_and_speed(words: list[str], example: str) -> tuple[str, float | None]:
    """Split 'Big Pond slow' into ('Big Pond', 0.5): the last word is metadata if it reads as one."""
    if not words:
        raise CommandError(f"name the landmark, e.g. '{example}'")
    speed = None
    last = words[-1].casefold()
    if len(words) > 1 and (last in ("slow", "fast", "impassable", "normal") or last.startswith("speed=")):
        try:
            speed = parse_speed(words[-1])
        except SketchError as exc:
            raise CommandError(str(exc)) from None
        words = words[:-1]
    return " ".join(words), speed


_LOOKS_LIKE_A_VERTEX = re.compile(r"[0-9.][,;]|[,;][-0-9.]")


def _parse_sketch(rest: str) -> SketchCommand:
    words = re.sub(r"\s*,\s*", ",", rest).split()  # "150, 300" is the vertex 150,300
    first_point = next((i for i, w in enumerate(words) if _POINT.match(w)), None)
    if first_point is None or first_point == 0:
        raise CommandError(f"a sketch is a label then vertices x,y in metres, e.g. '{SKETCH_EXAMPLE}'")
    if any(not ch.isprintable() for w in words[:first_point] for ch in w):
        try:  # the label's own refusal names the character (an escape's "0;" looks like a vertex)
            check_label(" ".join(words[:first_point]))
        except SketchError as exc:
            raise CommandError(str(exc)) from None
    odd = next((w for w in words[:first_point] if _LOOKS_LIKE_A_VERTEX.search(w)), None)
    if odd is not None:  # a mistyped first vertex would otherwise silently become part of the label
        raise CommandError(f"{odd!r} is not a vertex x,y in metres (e.g. 150,300): correct it, or rename the sketch")
    label = " ".join(words[:first_point])
    points: list[tuple[float, float]] = []
    tail: list[str] = []
    for w in words[first_point:]:
        m = _POINT.match(w)
        if m and not tail:
            points.append((_number(m.group(1), "vertex x"), _number(m.group(2), "vertex y")))
        else:
            tail.append(w)
    if len(tail) > 1:
        raise CommandError(
            f"after the vertices only one of slow, fast, impassable or speed=F may follow, got {' '.join(tail)!r}"
        )
    speed = None
    if tail:
        try:
            speed = parse_speed(tail[0])
        except SketchError as exc:
            raise CommandError(str(exc)) from None
    if len(points) < 3:
        raise CommandError(f"a sketch needs at least 3 vertices, got {len(points)}: e.g. '{SKETCH_EXAMPLE}'")
    return SketchCommand(label, tuple(points), speed)


def _parse_vertex(rest: str) -> VertexCommand:
    text = rest.replace(",", " ").replace("(", " ").replace(")", " ").split()
    if len(text) != 2:
        raise CommandError("a vertex is 'v X Y' in metres, e.g. 'v 120 340'")
    return VertexCommand(_number(text[0], "v X"), _number(text[1], "v Y"))


def _parse_speed(rest: str) -> ClockCommand:
    words = rest.split()
    if len(words) != 1:
        raise CommandError(
            f"say how fast, e.g. 'speed 2': simulated seconds per second, above 0 and at most {MAX_SPEED:g}"
        )
    value = _number(words[0].rstrip("x"), "speed")
    if not 0 < value <= MAX_SPEED:
        raise CommandError(f"speed must lie above 0 and at most {MAX_SPEED:g}, got {value:g}")
    return ClockCommand("speed", value)


def _parse_camera(rest: str, cameras: int) -> CameraCommand:
    words = rest.split()
    if len(words) != 1 or not (words[0].isascii() and words[0].isdecimal() and len(words[0]) <= 3):
        raise CommandError(f"say which camera, e.g. 'cam 3' (1 to {cameras}, 0 for the drone's)")
    index = int(words[0])
    if index > cameras:
        raise CommandError(f"there is no camera {index}: the scenario has cameras 1 to {cameras} (0 is the drone's)")
    return CameraCommand(index)


def parse_command(text: str, labels: tuple[str, ...], cameras: int) -> Command:
    """The command ``text`` says; :class:`CommandError` with what to type instead."""
    if len(text) > MAX_COMMAND_LENGTH:
        raise CommandError(
            f"the command is {len(text):,} characters long; at most {MAX_COMMAND_LENGTH:,} are read: "
            "shorten it (a long sketch can be drawn vertex by vertex with 'v')"
        )
    line = " ".join(text.split())
    if not line:
        raise CommandError("type a command, or 'help' for the list")
    lower = line.casefold()
    verb, _, rest = line.partition(" ")
    verb = verb.casefold()
    if lower in ANSWER_WORDS:
        return AnswerCommand(ANSWER_WORDS[lower])
    if verb in ("target", "the", "target's") or lower.startswith("target"):
        try:
            return StatementCommand(parse_statement(line, labels))
        except StatementError as exc:
            raise CommandError(str(exc)) from None
    command = _verb_command(verb, rest, cameras)
    if command is None:
        raise _unknown_command(verb, lower)
    return command


def _verb_command(verb: str, rest: str, cameras: int) -> Command | None:
    """The command a line starting with ``verb`` (lower case) says, the rest of the line being
    ``rest``; None when ``verb`` names no command."""
    if verb == "sketch":
        return _parse_sketch(rest)
    if verb == "v":
        return _parse_vertex(rest)
    if verb == "done":
        label, speed = _label_and_speed(rest.split(), "done Pond [slow]")
        return DoneCommand(label, speed)
    if verb == "remove":
        if not rest:
            raise CommandError("say which sketch the robot should stop asking about, e.g. 'remove Pond'")
        return RemoveCommand(rest)
    if verb in ("cam", "camera"):
        return _parse_camera(rest, cameras)
    if verb == "speed":
        return _parse_speed(rest)
    simple: dict[str, Command] = {
        "undo": UndoCommand(),
        "cancel": CancelCommand(),
        "pause": ClockCommand("pause"),
        "resume": ClockCommand("resume"),
        "toggle": ClockCommand("toggle"),
        "heatmap": ViewCommand("heatmap"),
        "legend": ViewCommand("legend"),
        "help": ViewCommand("help"),
        "?": ViewCommand("help"),
        "quit": ViewCommand("quit"),
    }
    if verb in simple:
        if rest:
            raise CommandError(f"'{verb}' takes nothing after it")
        return simple[verb]
    return None


def _unknown_command(verb: str, lower: str) -> CommandError:
    """The refusal of a line (``lower``, folded) whose first word ``verb`` names no command."""
    if any(word in _RELATION_WORDS for word in lower.split()):
        return CommandError(f"unknown command {verb!r}: a statement starts with 'target is', e.g. 'target is {lower}'")
    # Only words of some length are close to anything: one-letter answers would match every short slip.
    near = difflib.get_close_matches(verb, [v for v in VERBS if len(v) > 1], n=3, cutoff=0.7)
    if near:
        return CommandError(f"unknown command {verb!r}; did you mean {' or '.join(repr(v) for v in near)}?")
    return CommandError(f"unknown command {verb!r} ('help' lists them all)")


_RELATION_WORDS = frozenset(("north", "south", "east", "west", "inside", "in", "near", "on", "off", "road"))
"""Words that say a line was meant as a statement without its 'target is'."""


def line_kind(text: str) -> Literal["statement", "answer", "drawing", "other"]:
    """What a line is meant to do, judged by its first word alone (before it is parsed), so a
    mode that forbids it can say so even when the rest of the line is wrong too."""
    line = " ".join(text.split()).casefold()
    verb = line.partition(" ")[0]
    if line in ANSWER_WORDS:
        return "answer"
    if verb in ("target", "the", "target's") or line.startswith("target"):
        return "statement"
    if verb in ("sketch", "v", "done", "undo", "cancel", "remove"):
        return "drawing"
    return "other"


_RELATION_PHRASES = ("north of", "south of", "east of", "west of", "inside", "near", "on the road", "off the road")


def complete(text: str, labels: tuple[str, ...]) -> str | None:
    """The whole line ``text`` probably grows into (for the input's inline suggestion), or None.

    Completes command words, ``target is [not] <relation>`` phrases and sketch labels after a
    relation (never after ``done``, which needs a new label). Matching ignores case; the
    suggestion keeps what was typed.
    """
    if not text or text.endswith("  "):
        return None
    lower = text.casefold()
    for verb in (
        "sketch",
        "done",
        "undo",
        "cancel",
        "pause",
        "resume",
        "speed",
        "heatmap",
        "help",
        "quit",
        "cam",
        "target is",
    ):
        if len(lower) >= 2 and verb.startswith(lower) and verb != lower:
            return text + verb[len(lower) :]
    m = re.match(r"^(the )?target is (not |probably |not probably |probably not )?", lower)
    if m:
        rest = lower[m.end() :]
        if rest == "no" and not m.group(2):  # "not", more often than "north of", at this point
            return text + "t "
        for phrase in _RELATION_PHRASES:
            if phrase.startswith(rest) and phrase != rest and rest:
                return text + phrase[len(rest) :]
        for phrase in _RELATION_PHRASES[:6]:
            if rest.startswith(phrase + " "):
                typed = rest[len(phrase) + 1 :]
                return _complete_label(text, typed, labels)
        return None
    return None


def _complete_label(text: str, typed: str, labels: tuple[str, ...]) -> str | None:
    for label in labels:
        if label.casefold().startswith(typed) and label.casefold() != typed:
            return text + label[len(typed) :]
    return None
