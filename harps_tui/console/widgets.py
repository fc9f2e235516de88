"""The console's widgets: the map and camera (Line API, cached strips), telemetry, the question
panel, the event feed and the command line with completion and history.

The map and the camera draw a :class:`~harps.render.canvas.Canvas`; each row becomes one cached
:class:`~textual.strip.Strip` and only rows that changed are refreshed, which keeps the terminal
output of a steady session small (over SSH, bandwidth is the limit). Text
that comes from the operator, the scenario or a log (labels, statements, names) goes into
``Text`` objects and segments, never through markup, so ``[red]`` in a label is shown as typed;
and what reaches the screen through these widgets passes :func:`~harps.core.printable.visible`,
so a control character in it is shown, never obeyed by the terminal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rich.highlighter import Highlighter
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual.app import App
from textual.binding import Binding
from textual.events import Click, Key, Paste, Resize
from textual.geometry import Region, Size
from textual.message import Message
from textual.notifications import SeverityLevel
from textual.strip import Strip
from textual.suggester import Suggester
from textual.widget import Widget
from textual.widgets import Input

from harps.console.commands import complete
from harps.core.printable import visible
from harps.render.canvas import DEFAULT, PALETTE, Canvas

_STYLES: dict[tuple[int, int], Style] = {}


def _style(fg: int, bg: int) -> Style:
    key = (fg, bg)
    style = _STYLES.get(key)
    if style is None:
        style = _STYLES[key] = Style(
            color=None if fg == DEFAULT else PALETTE[fg], bgcolor=None if bg == DEFAULT else PALETTE[bg]
        )
    return style


def canvas_strips(canvas: Canvas) -> list[Strip]:
    """One strip per canvas row, consecutive cells of one style joined into one segment."""
    strips = []
    chars, fg, bg = canvas.chars, canvas.fg.tolist(), canvas.bg.tolist()
    for r in range(canvas.rows):
        row_chars = chars[r].tolist()
        row_fg, row_bg = fg[r], bg[r]
        segments = []
        start = 0
        for c in range(1, canvas.columns + 1):
            if c == canvas.columns or row_fg[c] != row_fg[start] or row_bg[c] != row_bg[start]:
                segments.append(Segment("".join(row_chars[start:c]), _style(row_fg[start], row_bg[start])))
                start = c
        strips.append(Strip(segments, canvas.columns))
    return strips


def visible_text(text: Text) -> Text:
    """``text`` with :func:`~harps.core.printable.visible` applied to its characters (newlines and
    tabs kept), its styles where they were; ``text`` itself when it has nothing to replace."""
    plain = text.plain
    shown = visible(plain, lines=True)
    if shown == plain:
        return text
    out = text.copy()
    out.plain = shown  # the same length: every style span still covers the same characters
    return out


class VisibleHighlighter(Highlighter):
    """Shows an input line's control characters as :func:`~harps.core.printable.visible` does, while
    the value keeps them, so the command that refuses them can say so."""

    def highlight(self, text: Text) -> None:
        """Replace ``text``'s control characters in place (the same length: the cursor still lines up)."""
        text.plain = visible(text.plain)


def set_titles(widget: Widget, title: str | None = None, subtitle: str | None = None) -> None:
    """Set a widget's border title and subtitle literally (no markup, controls made visible), only
    when they change.

    Textual repaints the whole widget on every assignment, even of the same text: for the map
    that was a full repaint every simulated second.
    """
    cache = widget.__dict__.setdefault("_harps_titles", {})
    for name, value in (("border_title", title), ("border_subtitle", subtitle)):
        if value is not None and cache.get(name) != value:
            cache[name] = value
            setattr(widget, name, Text(visible(value)))


class LiteralApp(App[None]):
    """An app whose notifications are always shown literally: their text carries labels, statements
    and file names, so it is never read as markup and its control characters are made visible."""

    def notify(
        self,
        message: str,
        *,
        title: str = "",
        severity: SeverityLevel = "information",
        timeout: float | None = None,
        markup: bool = False,
    ) -> None:
        """Show a notification of ``message`` (and ``title``) as typed; ``markup`` is ignored."""
        super().notify(
            visible(message, lines=True), title=visible(title), severity=severity, timeout=timeout, markup=False
        )


class CanvasView(Widget):
    """A widget showing a canvas through the Line API; :meth:`show` refreshes only changed rows."""

    DEFAULT_CSS = "CanvasView { height: 1fr; }"

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self._strips: list[Strip] = []
        self._keys: list[bytes] = []

    @property
    def canvas_size(self) -> Size:
        """Columns and rows available to draw."""
        return self.scrollable_content_region.size if self.is_mounted else Size(0, 0)

    def show(self, canvas: Canvas) -> None:
        """Display ``canvas``: rebuild its strips and refresh the rows that differ."""
        keys = [canvas.chars[r].tobytes() + canvas.fg[r].tobytes() + canvas.bg[r].tobytes() for r in range(canvas.rows)]
        if len(keys) != len(self._keys) or canvas.columns != (self._strips[0].cell_length if self._strips else -1):
            self._strips, self._keys = canvas_strips(canvas), keys
            self.refresh()
        else:
            changed = [r for r, k in enumerate(keys) if k != self._keys[r]]
            if changed:
                fresh = canvas_strips(Canvas(canvas.chars[changed], canvas.fg[changed], canvas.bg[changed]))
                width = self.size.width
                for r, strip in zip(changed, fresh, strict=False):
                    self._strips[r] = strip
                    self.refresh(Region(0, r, width, 1))
                self._keys = keys

    def render_line(self, y: int) -> Strip:
        if 0 <= y < len(self._strips):
            return self._strips[y]
        # A styled blank: Textual's monochrome filter (NO_COLOR) reads every segment's style.
        return Strip.blank(self.size.width, _style(DEFAULT, DEFAULT))

    def on_resize(self, event: Resize) -> None:
        self._keys = []
        self.post_message(self.Resized(self))

    @dataclass
    class Resized(Message):
        """The view changed size: redraw it."""

        view: CanvasView


class MapView(CanvasView, can_focus=True):
    """The overhead map; with focus, single-key shortcuts and a pointing cursor."""

    BINDINGS = [
        Binding("up", "cursor(0,-1)", "cursor", show=False),
        Binding("down", "cursor(0,1)", "cursor", show=False),
        Binding("left", "cursor(-1,0)", "cursor", show=False),
        Binding("right", "cursor(1,0)", "cursor", show=False),
        Binding("shift+up", "cursor(0,-5)", show=False),
        Binding("shift+down", "cursor(0,5)", show=False),
        Binding("shift+left", "cursor(-5,0)", show=False),
        Binding("shift+right", "cursor(5,0)", show=False),
        Binding("space", "vertex", "add vertex"),
        Binding("enter", "finish", "finish sketch / command line"),
        Binding("colon", "command_line", "command line"),
        Binding("escape", "command_line", "command line", show=False),
        Binding("backspace", "run('undo')", "undo vertex", show=False),
        Binding("y", "run('y')", "yes"),
        Binding("n", "run('n')", "no"),
        Binding("d", "run('d')", "don't know"),
        Binding("h", "run('heatmap')", "heatmap"),
        Binding("l", "run('legend')", "legend"),
        Binding("p", "toggle_pause", "pause"),
        *[Binding(str(i), f"run('cam {i}')", f"camera {i}", show=False) for i in range(10)],
    ]

    FOCUS_ON_CLICK = False
    """A click points (and adds a vertex while drawing); the keyboard stays where it was."""

    ANSWER_KEYS = frozenset("ynd")
    """Keys that answer the robot's question: bound only while one is waiting (the ANSWER mode)."""

    answering: bool = False
    """A question is waiting for its answer (set by the app from each view)."""

    def bound(self, key: str) -> bool:
        """Whether ``key`` is one of the map's shortcuts now (the answer keys only while a question waits)."""
        if key in self.ANSWER_KEYS and not self.answering:
            return False
        bindings = [*self.BINDINGS, *(self.app.BINDINGS if self.is_attached else [])]  # the app's: ? for help
        return any(isinstance(b, Binding) and key in b.key.split(",") for b in bindings)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "run" and parameters and parameters[0] in self.ANSWER_KEYS:
            return self.answering
        return True

    def press_key(self, key: str) -> None:
        """Carry out the map's single-key shortcut ``key`` (see :data:`MAP_KEYS`); any other key
        goes to the command line as typed."""
        if not self.bound(key):
            if len(key) == 1 and key.isprintable():
                self.post_message(self.TypeInCommandLine(key))
            return
        for binding in self.BINDINGS:
            if isinstance(binding, Binding) and binding.key == key:
                self.call_later(self.run_action, binding.action)
                return

    def on_key(self, event: Key) -> None:
        """A printable key the map does not bind now is the start of a command: it goes to the
        command line with that key, never to a shortcut (Esc+digit, which Textual reads as a
        glyph, is the camera it names)."""
        character = ESC_DIGIT_GLYPHS.get(event.character or "", event.character)
        if character is not None and character != event.character:
            event.prevent_default()
            event.stop()
            self.press_key(character)
            return
        if event.is_printable and event.character and not self.bound(event.key):
            event.prevent_default()
            event.stop()
            self.post_message(self.TypeInCommandLine(event.character))

    @dataclass
    class TypeInCommandLine(Message):
        """A key the map does not bind: focus the command line and type it there."""

        character: str

    @dataclass
    class RunLine(Message):
        """A map key stands for this command line: the app runs it as if typed."""

        text: str

    @dataclass
    class AddVertex(Message):
        """Space: a sketch vertex at the cursor."""

    @dataclass
    class ToCommandLine(Message):
        """Colon: focus the command line."""

    @dataclass
    class TogglePause(Message):
        """p: pause or resume the clock."""

    @dataclass
    class Finish(Message):
        """Enter on the map: finish the cursor sketch (or go to the command line)."""

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self._cursor: tuple[int, int] | None = None
        self.pointed = False
        """The operator clicked the map: its cursor is shown without the keyboard."""

    @property
    def cursor(self) -> tuple[int, int]:
        """(column, row) of the pointing cursor; the centre of the map until it is moved."""
        size = self.canvas_size
        c, r = self._cursor or (size.width // 2, size.height // 2)
        return min(max(c, 0), max(size.width - 1, 0)), min(max(r, 0), max(size.height - 1, 0))

    @dataclass
    class Clicked(Message):
        """A mouse click moved the cursor to a cell (the app adds a vertex while a sketch is drawn)."""

    def on_click(self, event: Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None or event.chain > 1:
            return  # on the border, or the second click of a double click (one vertex, not two)
        self.pointed = True
        self._cursor = (offset.x, offset.y)
        self._cursor = self.cursor  # clamped to the map
        self.post_message(self.Resized(self))
        self.post_message(self.Clicked())

    def on_focus(self) -> None:
        self.post_message(self.Resized(self))

    def on_blur(self) -> None:
        self.post_message(self.Resized(self))

    def action_cursor(self, dc: int, dr: int) -> None:
        c, r = self.cursor
        self._cursor = (c + dc, r + dr)
        self._cursor = self.cursor  # clamped to the map
        self.post_message(self.Resized(self))

    def action_vertex(self) -> None:
        self.post_message(self.AddVertex())

    def action_finish(self) -> None:
        self.post_message(self.Finish())

    def action_command_line(self) -> None:
        self.post_message(self.ToCommandLine())

    def action_toggle_pause(self) -> None:
        self.post_message(self.TogglePause())

    def action_run(self, text: str) -> None:
        self.post_message(self.RunLine(text))


class CommandSuggester(Suggester):
    """Inline completion of commands, statements and labels (right arrow accepts)."""

    def __init__(self, labels: Callable[[], tuple[str, ...]]) -> None:
        super().__init__(use_cache=False, case_sensitive=True)
        self._labels = labels

    async def get_suggestion(self, value: str) -> str | None:
        return complete(value, self._labels())


MAP_KEYS = frozenset("0123456789yndhlp")
"""The map's single-key shortcuts that Esc-then-key may carry from the command line."""

ESC_DIGIT_GLYPHS = {"¡": "1", "™": "2", "£": "3", "¢": "4", "∞": "5", "§": "6", "¶": "7", "•": "8", "ª": "9", "º": "0"}
"""Esc and a digit arriving in one read: Textual parses them as these glyphs (the macOS Option
table), so the digit they stand for is taken instead of the glyph."""


class CommandLine(Input):
    """The one command line: Enter runs it, up/down recall earlier lines, Esc goes to the map."""

    BINDINGS = [
        Binding("up", "history(-1)", "earlier command", show=False),
        Binding("down", "history(1)", "later command", show=False),
        Binding("escape", "leave", "to the map", show=False),
        Binding("tab", "complete", "complete", show=False),
    ]

    _recall: int | None
    """Where Up and Down are in the history (None: at the line being typed)."""

    class Leave(Message):
        """Esc: move focus to the map."""

    @dataclass
    class LeaveWith(Message):
        """Esc and a map key pressed together (a terminal sends them as Alt+key): move focus to the
        map and press ``key`` there, rather than typing a stray character into the line."""

        key: str

    async def _on_key(self, event: Key) -> None:
        # Enter is taken here, in the line's own queue of keys, not through a binding: a binding's
        # action runs later, after the keys of a burst behind it were typed into this line.
        if event.key == "enter":
            event.prevent_default()
            event.stop()
            self._submit_line()
            return
        # Over SSH, Esc and the key after it often arrive in one read and parse as alt+key, or
        # (Esc and a digit) as a glyph.
        key = event.key.removeprefix("alt+")
        digit = ESC_DIGIT_GLYPHS.get(event.character or "")
        if digit is not None or (event.key.startswith("alt+") and key in MAP_KEYS):
            event.prevent_default()
            event.stop()
            self.post_message(self.LeaveWith(digit or key))

    async def action_submit(self) -> None:
        """Enter (from elsewhere than a key, e.g. a Pilot): submit the line."""
        self._submit_line()

    def _submit_line(self) -> None:
        """The line is a command of its own: taken and emptied at once, so the keys after it (type-ahead,
        a burst over SSH) start the next line."""
        text = self.value
        self.value = ""
        self._recall = None
        self.post_message(self.Submitted(self, text))

    def _on_paste(self, event: Paste) -> None:
        """A paste of several lines is several commands, in order; a paste within one line is typed
        (by the Input's own handler, which Textual calls after this one)."""
        lines = event.text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        if len(lines) == 1:
            return
        event.prevent_default()
        event.stop()
        first, *rest = lines
        self.insert_text_at_cursor(first)
        for text in [self.value, *rest]:
            self.value = ""
            if text.strip():
                self.post_message(self.Submitted(self, text))
        self._recall = None

    def action_complete(self) -> None:
        """Tab: accept the completion shown (the command line keeps the focus)."""
        if self._suggestion:
            self.value = self._suggestion
            self.cursor_position = len(self.value)

    def __init__(self, labels: Callable[[], tuple[str, ...]], *, id: str | None = None) -> None:
        # select_on_focus off: coming back from the map must not let the next key replace the line.
        super().__init__(
            placeholder="type a command (help lists them); Esc: map keys",
            suggester=CommandSuggester(labels),
            highlighter=VisibleHighlighter(),
            id=id,
            select_on_focus=False,
        )
        self.history: list[str] = []
        self._recall = None

    def remember(self, text: str) -> None:
        """Add a run line to the history."""
        if text and (not self.history or self.history[-1] != text):
            self.history.append(text)
        self._recall = None

    def action_history(self, step: int) -> None:
        if not self.history:
            return
        i = len(self.history) if self._recall is None else self._recall
        i = min(max(i + step, 0), len(self.history))
        self._recall = i
        self.value = self.history[i] if i < len(self.history) else ""
        self.cursor_position = len(self.value)

    def action_leave(self) -> None:
        self.post_message(self.Leave())


class Panel(Widget):
    """A fixed-size text panel whose content is always a literal ``Text``.

    ``show`` repaints only this widget and only when the text changed, because ``Static.update``
    asks for a new layout, which repaints the whole screen (decision record 015).
    """

    DEFAULT_CSS = "Panel { height: 1; }"

    def __init__(self, *, id: str | None = None, classes: str | None = None, wrap: bool = True) -> None:
        super().__init__(id=id, classes=classes)
        self._text = Text()
        self.wrap = wrap
        """False: each line is cut to the panel's width with an ellipsis instead of wrapping."""

    @property
    def text(self) -> Text:
        """What the panel shows."""
        return self._text

    def show(self, text: Text) -> None:
        """Display ``text`` (its control characters made visible); repaints only when it changed."""
        text = visible_text(text)
        if text == self._text:
            return
        self._text = text
        self.refresh()

    def render(self) -> Text:
        if self.wrap:
            return self._text
        width = self.content_region.width
        lines = self._text.split("\n")
        for line in lines:
            line.truncate(width, overflow="ellipsis")
        return Text("\n").join(lines)


MIN_WIDTH, MIN_HEIGHT = 80, 24
"""The smallest terminal the layouts are made for: below it a notice replaces them."""
COMPACT_WIDTH, COMPACT_HEIGHT = 120, 36
"""Below either, the compact layout."""


class TooSmall(Panel):
    """What the screen shows instead of its layout when the terminal is below :data:`MIN_WIDTH` x
    :data:`MIN_HEIGHT` (a layout squeezed further drops keys and cuts figures)."""

    def explain(self, size: Size, running: str) -> None:
        self.show(
            Text(
                f"Terminal too small: {size.width}x{size.height}.\n"
                f"HARPS needs at least {MIN_WIDTH}x{MIN_HEIGHT}: enlarge the window.\n{running}",
                style="bold",
                justify="center",
            )
        )


def apply_size_classes(screen: Widget, size: Size, running: str = "") -> None:
    """The layout classes for a terminal of ``size``: ``-compact`` below the full layout's size,
    ``-too-small`` (with :class:`TooSmall`'s notice, ``running`` its last line) below the minimum."""
    small = size.width < MIN_WIDTH or size.height < MIN_HEIGHT
    screen.set_class(size.width < COMPACT_WIDTH or size.height < COMPACT_HEIGHT, "-compact")
    screen.set_class(small, "-too-small")
    if small:
        for notice in screen.query(TooSmall):
            notice.explain(size, running)
