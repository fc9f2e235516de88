"""Fuzzing the operator's command and statement parsers with seeded random lines.

Lines are built from the commands' own words, numbers, vertices and punctuation, then mutated
(characters dropped, repeated, swapped, control and C1 characters and long digit runs inserted),
so most of them get deep into a parser before they fail. Every line must parse or be refused with
a :class:`CommandError`; nothing else may escape. The slowest lines are timed again (best of 3,
so a scheduling hiccup on a busy machine is not counted) and must each parse in 10 ms.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest

from harps.console.commands import MAX_COMMAND_LENGTH, VERBS, CommandError, parse_command
from harps.core.domain.codebook import RELATION_NAMES
from tests.support.fuzz_budget import examples
from tests.support.outcomes import returned_or_raised

LABELS = ("Pond", "Big Pond", "Town", "Café", "橋")
WORDS = (
    *VERBS,
    *RELATION_NAMES,
    "target", "is", "not", "probably", "of", "the", "seen", "by", "cam", "near", "on", "a", "road",
    "slow", "fast", "impassable", "normal", "speed=0.5", "speed=", "yes", "no", "y", "n", "d", "null",
    *LABELS,
)  # fmt: skip
NASTY = ("\x1b[2J", "\x1b]0;x\x07", "\x9b", "\x00", "\u202e", "[bold]", "[/]", "$\\foo{$", "%s", "{}", "\\")
SLOWEST_ALLOWED_S = 0.010


def _number(rng: np.random.Generator) -> str:
    kind = rng.integers(6)
    if kind == 0:
        return str(int(rng.integers(-50, 1100)))
    if kind == 1:
        return f"{rng.uniform(-10, 1100):.{int(rng.integers(0, 4))}f}"
    if kind == 2:
        return f"{rng.uniform(0, 10):.1e}"
    if kind == 3:
        word: str = rng.choice(["nan", "inf", "-inf", "1e999", "1_000", ".", "-", "+.5", "0x10"])
        return word
    if kind == 4:
        return "1" * int(rng.integers(50, 3000))  # long digit runs: the old vertex regex was quadratic in them
    return str(rng.integers(0, 10))


def _token(rng: np.random.Generator) -> str:
    kind = rng.integers(10)
    if kind < 5:
        return str(rng.choice(WORDS))
    if kind < 8:
        sep = rng.choice([",", ", ", " , ", ";"])
        point = f"{_number(rng)}{sep}{_number(rng)}"
        return f"({point})" if rng.random() < 0.2 else point
    if kind == 8:
        return _number(rng)
    return str(rng.choice(NASTY))


def _mutate(line: str, rng: np.random.Generator) -> str:
    chars = list(line)
    for _ in range(int(rng.integers(0, 4))):
        if not chars:
            break
        i = int(rng.integers(len(chars)))
        op = rng.integers(4)
        if op == 0:
            del chars[i]
        elif op == 1:
            chars.insert(i, chars[i] * int(rng.integers(1, 40)))
        elif op == 2:
            control = (int(rng.integers(0, 32)), int(rng.integers(0x80, 0xA0)), 0x7F)
            chars.insert(i, chr(control[int(rng.integers(3))]))
        else:
            j = int(rng.integers(len(chars)))
            chars[i], chars[j] = chars[j], chars[i]
    return "".join(chars)


def fuzz_lines(n: int, seed: int) -> list[str]:
    """``n`` seeded random command lines (see the module docstring)."""
    rng = np.random.default_rng(seed)
    lines = []
    for _ in range(n):
        line = " ".join(_token(rng) for _ in range(int(rng.integers(0, 12))))
        if rng.random() < 0.3:
            line = "target is " + line
        lines.append(_mutate(line, rng) if rng.random() < 0.5 else line)
    return lines


def _parse(line: str) -> None:
    with contextlib.suppress(CommandError):
        parse_command(line, LABELS, 7)


def test_every_fuzzed_line_parses_or_is_refused_in_one_clear_error() -> None:
    lines = fuzz_lines(examples(3000), seed=1)
    timings = []
    refused = 0
    for line in lines:
        start = time.perf_counter()
        outcome = returned_or_raised(CommandError, parse_command, line, LABELS, 7)
        timings.append((time.perf_counter() - start, line))
        if isinstance(outcome, CommandError):
            refused += 1
            assert str(outcome), repr(line)
            assert "\n" not in str(outcome), repr(line)
    assert 0 < refused < len(lines)  # the generator reaches both outcomes
    for _, line in sorted(timings, reverse=True)[:20]:
        best = min(_timed(line) for _ in range(3))
        assert best <= SLOWEST_ALLOWED_S, f"{best * 1000:.1f} ms for a line of {len(line)} characters: {line[:80]!r}"


def _timed(line: str) -> float:
    start = time.perf_counter()
    _parse(line)
    return time.perf_counter() - start


def test_an_overlong_line_is_refused_quickly_with_what_to_do() -> None:
    line = "sketch A " + "1" * 20000 + "x"
    assert min(_timed(line) for _ in range(3)) <= SLOWEST_ALLOWED_S
    with pytest.raises(CommandError) as refused:  # an overlong line is never accepted
        parse_command(line, LABELS, 7)
    assert f"at most {MAX_COMMAND_LENGTH:,}" in str(refused.value)
    assert "'v'" in str(refused.value)


def test_a_long_digit_run_just_under_the_cap_parses_in_linear_time() -> None:
    line = "sketch A " + "1" * (MAX_COMMAND_LENGTH - 20) + "x"
    assert min(_timed(line) for _ in range(3)) <= SLOWEST_ALLOWED_S
