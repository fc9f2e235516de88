"""The operator's statement language: parse ``Target is [not] [probably] <relation> [of] <label>``.

Matching ignores case. Relations take the aliases an operator types: ``N``/``north``/``north
of``/``to the north of`` (and the same for S, E, W), ``in``/``inside``/``inside of``/``within``,
``near``/``near to``/``close to``/``next to``. Mode statements: ``Target is [not] on the road``
(``on a road``, ``on road``) and ``Target is off road`` (``off the road``, ``on foot``).
``not`` and ``probably`` may come in either order; ``isn't`` means ``is not``. A final ``.`` or
``!`` is ignored. Anything else raises :class:`StatementError`, whose message lists the nearest
valid relations or labels.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from harps.core.domain.codebook import CAMERA_LABEL, POINT_LABEL, Question, normalise_label, reference_phrase
from harps.core.errors import StatementError

_COMPASS = {"north": "n", "south": "s", "east": "e", "west": "w"}


def _relation_aliases() -> dict[tuple[str, ...], str]:
    aliases: dict[tuple[str, ...], str] = {}
    for word, letter in _COMPASS.items():
        for phrase in (word, f"{word} of", f"to the {word} of", letter, f"{letter} of"):
            aliases[tuple(phrase.split())] = word
    for phrase in ("in", "inside", "inside of", "within"):
        aliases[tuple(phrase.split())] = "inside"
    for phrase in ("near", "near to", "close to", "next to"):
        aliases[tuple(phrase.split())] = "near"
    return aliases


RELATION_ALIASES: dict[tuple[str, ...], str] = _relation_aliases()
"""Word sequences that name a relation (lower case) -> the relation."""
MODE_PHRASES: dict[tuple[str, ...], bool] = {
    ("on", "the", "road"): True,
    ("on", "a", "road"): True,
    ("on", "road"): True,
    ("on", "the", "roads"): True,
    ("off", "road"): False,
    ("off", "the", "road"): False,
    ("off-road",): False,
    ("on", "foot"): False,
}
"""Mode phrases -> whether they say the target is on a road."""
HEDGES = ("probably", "likely")
"""Words that hedge a statement."""


@dataclass(frozen=True)
class Statement:
    """A parsed statement about the target."""

    relation: str
    """One of RELATION_NAMES ("road" for mode statements)."""
    label: str | None
    """The sketch's label as the codebook spells it; None for mode statements."""
    negated: bool = False
    """True for "is not"."""
    hedged: bool = False
    """True for "probably"."""

    @property
    def question(self) -> Question:
        """The question whose relation this statement answers."""
        return Question(self.relation, self.label)

    @property
    def holds(self) -> bool:
        """Whether the statement says the question's relation holds."""
        return not self.negated

    def render(self) -> str:
        """The statement in the canonical form the parser reads back."""
        hedge = " probably" if self.hedged else ""
        neg = " not" if self.negated else ""
        if self.relation == "road":
            return f"Target is{hedge}{neg} on the road"
        reference = reference_phrase(self.relation, self.label)
        if reference is not None:
            return f"Target is{hedge}{neg} {reference}"
        phrase = f"{self.relation.capitalize()} of" if self.relation in _COMPASS else self.relation
        return f"Target is{hedge}{neg} {phrase} {self.label}"


def _suggest(word: str, choices: list[str], n: int = 3) -> str:
    """The choices near ``word`` ignoring case, or "" when none is."""
    folded = {c.casefold(): c for c in choices}
    near = difflib.get_close_matches(word.casefold(), list(folded), n=n, cutoff=0.6)
    return ", ".join(folded[c] for c in near)


def _relation_words() -> list[str]:
    return sorted({" ".join(k) for k in RELATION_ALIASES} | {" ".join(k) for k in MODE_PHRASES})


def _reference_statement(rest: tuple[str, ...], negated: bool, hedged: bool) -> Statement | None:
    """A statement about a reference region, which needs no sketch: "seen by cam 3" (or "in view
    of cam 3", "visible in cam 3") and "near 430,210" (a map point in metres)."""
    for lead in (("seen", "by"), ("in", "view", "of"), ("visible", "in"), ("visible", "to"), ("seen", "in")):
        if rest[: len(lead)] == lead:
            label = " ".join(rest[len(lead) :])
            if CAMERA_LABEL.match(label) or CAMERA_LABEL.match(label.replace("camera", "cam")):
                return Statement("inside", "cam " + label.split()[-1], negated=negated, hedged=hedged)
            raise StatementError(f"say which camera, e.g. 'target is seen by cam 3', got {label!r}")
    if rest[:1] in (("near",), ("at",)) and len(rest) >= 2:
        point = "".join(rest[1:])  # "430, 210" is the point 430,210
        match = POINT_LABEL.match(point)
        if match is not None:
            x, y = float(match.group(1)), float(match.group(2))
            return Statement("inside", f"{x:g},{y:g}", negated=negated, hedged=hedged)
    return None


def parse_statement(text: str, labels: tuple[str, ...] | list[str]) -> Statement:
    """Parse a statement against the codebook's ``labels``; :class:`StatementError` when it is not one."""
    if not isinstance(text, str):
        raise StatementError("a statement is text such as 'Target is north of Pond'")
    cleaned = text.strip()
    while cleaned and cleaned[-1] in ".!":
        cleaned = cleaned[:-1].rstrip()
    words = cleaned.split()
    lower = [w.casefold() for w in words]
    i, negated = _after_target_is(lower)
    i, negated, hedged = _after_qualifiers(lower, i, negated)
    rest = tuple(lower[i:])
    if not rest:
        raise StatementError(
            f"say where the target is, e.g. 'north of <label>'; relations: {', '.join(_relation_words())}"
        )
    if rest in MODE_PHRASES:
        on_road = MODE_PHRASES[rest]
        return Statement("road", None, negated=(negated == on_road), hedged=hedged)
    reference = _reference_statement(rest, negated, hedged)
    if reference is not None:
        return reference
    return _relation_statement(words, i, labels, negated, hedged)


def _after_target_is(lower: list[str]) -> tuple[int, bool]:
    """Where the words after "[The] Target is" (or "isn't") start, and whether "isn't" negated it."""
    i = 0
    if lower[:1] == ["the"]:
        i = 1
    if lower[i : i + 1] != ["target"]:
        raise StatementError("a statement starts with 'Target is', e.g. 'Target is north of Pond'")
    i += 1
    negated = False
    if lower[i : i + 1] == ["is"]:
        i += 1
    elif lower[i : i + 1] in (["isn't"], ["isnt"]):
        i += 1
        negated = True
    else:
        raise StatementError("expected 'is' after 'Target', e.g. 'Target is north of Pond'")
    return i, negated


def _after_qualifiers(lower: list[str], i: int, negated: bool) -> tuple[int, bool, bool]:
    """Past the "not" and the hedges from word ``i`` on, in any order: (where the rest starts,
    negated, hedged). A second "not" is refused."""
    hedged = False
    while i < len(lower) and (lower[i] == "not" or lower[i] in HEDGES):
        if lower[i] == "not":
            if negated:
                raise StatementError("'not' appears twice: say 'Target is not ...' once")
            negated = True
        else:
            hedged = True
        i += 1
    return i, negated, hedged


def _relation_statement(
    words: list[str], i: int, labels: tuple[str, ...] | list[str], negated: bool, hedged: bool
) -> Statement:
    """The statement "<relation> [of] <label>" that ``words`` say from word ``i`` on."""
    rest = tuple(w.casefold() for w in words[i:])
    by_label = {normalise_label(label).casefold(): normalise_label(label) for label in labels}
    matches = sorted((k for k in RELATION_ALIASES if rest[: len(k)] == k), key=len, reverse=True)
    if not matches:
        near = _suggest(rest[0], _relation_words())
        hint = f"did you mean: {near}?" if near else f"relations: {', '.join(_relation_words())}"
        raise StatementError(f"unknown relation {words[i]!r}; {hint}")
    for phrase in matches:  # longest alias first; the first one followed by a known label wins
        label_text = " ".join(words[i + len(phrase) :])
        if not label_text:
            continue
        key = normalise_label(label_text).casefold()
        if key in by_label:
            return Statement(RELATION_ALIASES[phrase], by_label[key], negated=negated, hedged=hedged)
    raise _no_such_label(" ".join(words[i + len(matches[0]) :]), " ".join(matches[0]), by_label)


def _no_such_label(label_text: str, relation: str, by_label: dict[str, str]) -> StatementError:
    """The refusal of ``label_text`` after the longest ``relation`` phrase: no known sketch is named."""
    if not label_text:
        return StatementError(f"name a sketch after {relation!r}, e.g. 'Target is north of Pond'")
    if not by_label:
        return StatementError(f"no sketch called {label_text!r}: there are no sketches yet; sketch the landmark first")
    first, joined, second = label_text.partition(" and ")
    if joined:
        return StatementError(f"one statement at a time: say 'target is {relation} {first}', then the part after 'and'")
    known = sorted(by_label.values(), key=str.casefold)
    near = _suggest(label_text, known)
    return StatementError(
        f"no sketch called {label_text!r}; "
        + (f"nearest: {near}" if near else f"the sketches are {', '.join(known[:8])}")
    )
