"""Text from files, logs and operators made safe to show on a terminal.

A string read from a session log, a scenario file, a file name or the operator's keyboard is
data. Written to a terminal as it is, its control characters are obeyed instead of shown: ESC
and the C1 CSI (U+009B) start escape sequences that can set the window title, clear the screen,
write the clipboard (OSC 52) or plant a hyperlink (OSC 8); bidirectional overrides make a label
read differently from what it holds. :func:`visible` shows each such character as one visible
character instead, and leaves the rest (accents, CJK, emoji) as they are.

The replacement keeps the string's length, character for character, so it can be applied to a
styled text (its style spans stay where they were), to an input line (the cursor still indexes
the value) and to a grid of one-character cells.
"""

from __future__ import annotations

REPLACEMENT = "\ufffd"
"""Shown for a C1 control or an invisible formatting character: no picture exists for those."""
_C0_PICTURES = {code: chr(0x2400 + code) for code in range(0x20)}
"""U+0000-U+001F as their Control Pictures: ESC as "␛", BEL as "␇", newline as "␊"."""
_FORMATTING = (
    0x061C,  # Arabic letter mark
    0x200E,  # left-to-right mark
    0x200F,  # right-to-left mark
    0x2028,  # line separator: some terminals and Rich break the line on it
    0x2029,  # paragraph separator
    *range(0x202A, 0x202F),  # bidi embeddings and overrides (LRE, RLE, PDF, LRO, RLO)
    *range(0x2066, 0x206A),  # bidi isolates (LRI, RLI, FSI, PDI)
)
_ONE_LINE: dict[int, str] = {
    **_C0_PICTURES,
    0x7F: "\u2421",  # DEL as "␡"
    **dict.fromkeys(range(128, 160), REPLACEMENT),
    **dict.fromkeys(_FORMATTING, REPLACEMENT),
}
_LINES: dict[int, str] = {code: shown for code, shown in _ONE_LINE.items() if code not in (0x09, 0x0A)}


def visible(text: str, *, lines: bool = False) -> str:
    """``text`` with every character a terminal would act on replaced by one visible character.

    C0 controls (U+0000-U+001F) become their Control Pictures ("\\x1b" is shown as "␛"), DEL
    becomes "␡", and the C1 controls (U+0080-U+009F) and the invisible bidirectional and
    line-breaking formatting characters become "\ufffd". With ``lines`` true, newline and tab
    are kept (for text shown over several lines); otherwise they are shown too, so one field
    stays on one line. Every other character is kept, and the result has the same length.
    """
    return text.translate(_LINES if lines else _ONE_LINE)
