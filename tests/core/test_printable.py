"""visible(): every character a terminal would act on is shown as one visible character instead."""

from __future__ import annotations

import unicodedata

from hypothesis import given
from hypothesis import strategies as st

from harps.core.printable import REPLACEMENT, visible


def test_escape_sequences_are_shown_not_obeyed() -> None:
    assert visible("\x1b]0;pwned\x07") == "␛]0;pwned␇"
    assert visible("\x1b[2J") == "␛[2J"
    assert visible("a\x00b\x7fc") == "a␀b␡c"
    assert visible("\x9b31m red") == f"{REPLACEMENT}31m red"  # the C1 CSI, one byte for ESC [
    assert visible("\x85\x80\x9f") == REPLACEMENT * 3


def test_bidi_overrides_and_line_separators_are_shown() -> None:
    for code in (0x202A, 0x202B, 0x202C, 0x202D, 0x202E, 0x2066, 0x2067, 0x2068, 0x2069, 0x200E, 0x200F, 0x2028):
        assert visible(f"a{chr(code)}b") == f"a{REPLACEMENT}b", hex(code)


def test_ordinary_text_is_kept_as_it_is() -> None:
    for text in ("Café", "橋", "池塘 🌲", "Cafe\u0301", "[bold]Pond[/]", "Zürich-Nord (2)", "👨\u200d👩\u200d👧"):
        assert visible(text) == text


def test_newlines_and_tabs_are_kept_only_for_text_of_several_lines() -> None:
    assert visible("a\nb\tc") == "a␊b␉c"
    assert visible("a\nb\tc\x1b", lines=True) == "a\nb\tc␛"
    assert visible("a\r\nb", lines=True) == "a␍\nb"  # a carriage return would overwrite the line


UNSAFE = frozenset(
    [*range(0x20), *range(0x7F, 0xA0), 0x061C, 0x200E, 0x200F, 0x2028, 0x2029, *range(0x202A, 0x202F)]
    + [*range(0x2066, 0x206A)]
)


@given(st.text())
def test_the_result_keeps_the_length_and_holds_nothing_a_terminal_acts_on(text: str) -> None:
    shown = visible(text)
    assert len(shown) == len(text)  # styles, cursors and cells still line up
    assert not any(ord(ch) in UNSAFE for ch in shown)
    assert visible(shown) == shown
    for before, after in zip(text, shown, strict=True):
        if ord(before) not in UNSAFE:
            assert after == before
        else:
            assert unicodedata.category(after) == "So" or after == REPLACEMENT
