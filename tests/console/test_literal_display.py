"""What the console's widgets draw of data: literal text, control characters made visible, styles kept.

The bytes a terminal receives are checked end to end in test_pty.py; these tests pin each place
where text enters the screen.
"""

from __future__ import annotations

from pathlib import Path

from rich.text import Text

from harps.console.widgets import CommandLine, Panel, set_titles, visible_text
from harps.render.canvas import Canvas
from tests.support.console_apps import console_app

ESCAPES = "\x1b]0;pwned\x07\x9b31m"
SHOWN = "␛]0;pwned␇\ufffd31m"
IN_TEXT = "␛]0;pwned\ufffd31m"
"""What a Rich ``Text`` made of :data:`ESCAPES` shows: Rich itself drops the BEL."""


def test_a_styled_text_keeps_its_styles_where_they_were() -> None:
    text = Text("t 5 ")
    text.append(f"Pond{ESCAPES}", style="bold yellow")
    text.append(" ok\nnext", style="green")
    shown = visible_text(text)
    assert shown.plain == f"t 5 Pond{IN_TEXT} ok\nnext"  # the newline kept: a text of several lines
    assert [(s.start, s.end, str(s.style)) for s in shown.spans] == [(s.start, s.end, str(s.style)) for s in text.spans]
    assert text.plain == f"t 5 Pond{ESCAPES}".replace("\x07", "") + " ok\nnext"  # the original is left alone
    clean = Text("Café 橋 [bold]")
    assert visible_text(clean) is clean


def test_a_canvas_label_is_centred_and_drawn_visibly() -> None:
    canvas = Canvas.blank(20, 1)
    canvas.text(10, 0, "Weir\x1b[2J", centred=True)
    assert canvas.row_text(0) == "      Weir␛[2J      "


async def test_panels_titles_notifications_and_the_command_line_show_what_they_hold(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(120, 40)) as pilot:
        reply = app.query_one("#reply", Panel)
        reply.show(Text(f"sketch {ESCAPES} [b]x[/b]", style="red"))
        assert reply.text.plain == f"sketch {IN_TEXT} [b]x[/b]"
        assert reply.text.style == "red"
        feed = app.query_one("#feed", Panel)
        set_titles(feed, f"events {ESCAPES}")
        assert str(feed.border_title) == f"events {SHOWN}"
        app.notify(f"said: {ESCAPES}", title=f"typed {ESCAPES}", markup=True)
        await pilot.pause()
        note = list(app._notifications)[-1]
        assert (note.message, note.title, note.markup) == (f"said: {SHOWN}", f"typed {SHOWN}", False)
        line = app.query_one(CommandLine)
        pasted = "sketch Mill\x1b[2J\x9bX 215,330 300,300 330,230 240,190"
        line.value = pasted
        await pilot.pause()
        assert line.render_line(0).text.startswith("sketch Mill␛[2J\ufffdX 215,330")
        await pilot.press("enter")
        await pilot.pause()
        assert "contains U+001B" in reply.text.plain
        assert app.live.labels == ()
        assert line.value == ""  # refused: the next line starts clean
        assert line.history[-1] == pasted  # and Up recalls the refused one for correcting
