"""Argument types and the one-line-error parser shared by the ``harps`` command line and the benchmark scripts.

A mistake on a command line ends with one line on stderr that says what was wrong and what was
expected, and exit code 2: the types below raise argparse's ``ArgumentTypeError``, which
:class:`OneLineParser` reports that way (never a traceback, never a usage dump).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

from harps.core.errors import HarpsError

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class UsageError(HarpsError):
    """A mistake in the command line: reported in one line with exit code 2."""


MAX_SIMULATIONS = 1_000_000
"""Simulations per decision at most: a bound on how long one decision takes (longer in the close
search, which multiplies the budget), so on how long a stop request (SIGTERM) waits; the console's
anytime search is not bound by it."""
MAX_PARTICLES = 1_000_000
"""Belief particles at most: a bound on the belief's memory and on the time a simulated second of filtering takes."""


class OneLineParser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of a usage dump.

    An option no parser knows is reported by the subcommand it was given to (``harps study: ...
    (see 'harps study --help')``), where argparse would name the top-level command's help.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.subcommands: Mapping[str, argparse.ArgumentParser] = {}
        """The subcommands' parsers by name (filled by whoever adds them)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n(see '{self.prog} --help')\n")

    def field_changes(self, option: str, items: list[str], cls: type) -> dict[str, Any]:
        """:func:`field_changes` of ``items`` given as ``option``; a bad pair ends the run in one line."""
        try:
            return field_changes(items, cls)
        except ValueError as exc:
            self.error(f"{option}: {exc}")
            raise  # error() exits; this keeps the type checker sure of it

    def parse_args(self, args: Any = None, namespace: Any = None) -> argparse.Namespace:  # type: ignore[override]
        # typed here: with namespace Any, parse_known_args's overloads give Any
        known: tuple[argparse.Namespace, list[str]] = self.parse_known_args(args, namespace)
        parsed, extra = known
        if extra:
            owner = self.subcommands.get(str(getattr(parsed, "command", "")), self)
            owner.error(f"unrecognized arguments: {' '.join(extra)}")
        return parsed


def typed(convert: Callable[[str], Any], accept: Callable[[Any], bool], expected: str) -> Callable[[str], Any]:
    """An argparse type: ``convert`` the text, then ``accept`` the value, else say what was expected."""

    def parse(text: str) -> Any:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


positive_int = typed(int, lambda v: v >= 1, "a whole number of at least 1")
non_negative_int = typed(int, lambda v: v >= 0, "a whole number of at least 0")
positive_float = typed(float, lambda v: math.isfinite(v) and v > 0, "a positive number")
probability = typed(float, lambda v: 0.0 <= v <= 1.0, "a number between 0 and 1")
significance = typed(float, lambda v: 0.0 < v < 1.0, "a threshold between 0 and 1, both excluded")
"""A test's significance threshold (alpha)."""
simulations = typed(
    int, lambda v: 1 <= v <= MAX_SIMULATIONS, f"a whole number of simulations from 1 to {MAX_SIMULATIONS:,}"
)
particles = typed(int, lambda v: 1 <= v <= MAX_PARTICLES, f"a whole number of particles from 1 to {MAX_PARTICLES:,}")


def seed_range(text: str) -> range:
    """An argparse type: the seeds of ``first-last`` (both included) or of one seed ``first``."""
    first, dash, last = text.partition("-")
    try:
        start = int(first)
        stop = int(last) if dash else start
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected seeds as first-last or one seed (whole numbers of at least 0, e.g. 601-1000), got {text!r}"
        ) from None
    if start < 0 or stop < start:
        raise argparse.ArgumentTypeError(f"expected first-last with 0 <= first <= last, got {text!r}")
    return range(start, stop + 1)


def seed_text(seeds: range) -> str:
    """``first-last`` of a range :func:`seed_range` made (how result files record their seeds)."""
    return f"{seeds.start}-{seeds.stop - 1}"


def output_file(text: str) -> str:
    """An argparse type: a file that can be written, checked before any work is done."""
    folder = os.path.dirname(text) or "."
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder: give a file name")
    if not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"the folder of {text!r} does not exist: create it or give another path")
    if not os.access(folder, os.W_OK):
        raise argparse.ArgumentTypeError(f"the folder of {text!r} cannot be written to: give another path")
    return text


def _fits(value: Any, kind: Any) -> bool:
    """Whether a JSON value fits a dataclass field's type (a bool is no number here)."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        return any(_fits(value, part) for part in typing.get_args(kind))
    if origin is typing.Literal:
        return value in typing.get_args(kind)
    if kind is type(None):
        return value is None
    if kind is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(kind, type) and isinstance(value, kind)


def _describe(kind: Any) -> str:
    """A field's type in words: ``int or None``, ``one of mean, max``."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(part) for part in typing.get_args(kind))
    if origin is typing.Literal:
        return "one of " + ", ".join(str(choice) for choice in typing.get_args(kind))
    return "None" if kind is type(None) else getattr(kind, "__name__", str(kind))


def field_changes(items: list[str], cls: type) -> dict[str, Any]:
    """``FIELD=VALUE`` pairs for the dataclass ``cls``: each value JSON (``4000``, ``null``, ``true``)
    or a bare word for a named choice, of the field's type. ValueError says what is wrong."""
    kinds = typing.get_type_hints(cls)
    changes: dict[str, Any] = {}
    for item in items:
        key, equals, text = item.partition("=")
        if key not in kinds:
            raise ValueError(f"no {cls.__name__} field {key!r} (fields: {', '.join(sorted(kinds))})")
        if not equals or not text:
            raise ValueError(f"{item!r}: give FIELD=VALUE, e.g. {key}=...")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text  # a bare word: one of a field's named choices, checked next
        if not _fits(value, kinds[key]):
            raise ValueError(f"{item!r}: {key} takes {_describe(kinds[key])}, got {text!r}")
        changes[key] = value
    return changes
