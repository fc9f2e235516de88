"""The console's other screens: help, the end-of-trial result, and the questionnaires."""

from __future__ import annotations

from rich.errors import StyleSyntaxError
from rich.style import Style
from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen, Screen
from textual.widgets import Input, Static

from harps.console.controller import MissionFigures
from harps.console.widgets import VisibleHighlighter
from harps.core.domain.scenario import Scenario
from harps.core.mission.asking import outcome_phrase
from harps.core.mission.events import TrialEnded
from harps.core.mission.survey import SCALE_MAX, SURVEY_ITEMS, RatingError, SurveyItem, parse_rating
from harps.core.printable import visible
from harps.render.canvas import HEAT_COLORS

COMMAND_HELP: tuple[tuple[str, str], ...] = (
    ("sketch LABEL x,y x,y x,y ... [slow|fast|impassable|speed=F]", "sketch a landmark from its vertices (metres)"),
    ("v X Y", "add a vertex to the sketch being drawn"),
    ("done LABEL [slow|fast|impassable|speed=F]", "finish that sketch under a label"),
    ("undo / cancel", "drop the last vertex / the whole draft"),
    ("PgUp / PgDn", "page back through the event feed's history / forward to the newest"),
    ("legend (l on the map)", "what every glyph and colour on the map means"),
    ("remove LABEL", "the robot stops asking about that sketch (it stays on the map; statements still count)"),
    (
        "target is [not] [probably] north of|south of|east of|west of|inside|near LABEL",
        "tell the robot where the target is (name the landmark nearest it)",
    ),
    ("target is [not] on the road / target is off the road", "tell the robot how the target moves"),
    (
        "target is [not] seen by cam N / near X,Y",
        "tell the robot what a camera shows, or that the target is near a map point",
    ),
    ("y / n / d", "answer the robot's question: yes, no, don't know"),
    ("cam N", "show camera N (0 = the drone's camera)"),
    ("pause / resume / toggle / speed X", "the simulation clock (X simulated seconds per second)"),
    ("heatmap", "show or hide the robot's belief on the map"),
    ("help / quit", "this screen / end the session (the log is kept)"),
)
KEY_HELP: tuple[tuple[str, str], ...] = (
    (
        "modes",
        "COMMAND: keys type into the command line; MAP: single-key shortcuts; ANSWER: the map"
        " while a question waits (y n d answer). The footer shows the mode and its keys",
    ),
    ("Esc", "command line -> map (single-key shortcuts); on the map, back to the command line"),
    (": or Enter", "map -> command line (Enter finishes a cursor sketch first)"),
    ("any other key on the map", "goes to the command line, as typed"),
    ("mouse click", "moves the map cursor (and adds a vertex while a sketch is drawn); the keyboard stays"),
    ("arrows (shift: x5)", "move the map cursor"),
    ("space / backspace", "add a vertex at the cursor / undo it"),
    ("1-7, 0 (or Esc then the digit)", "camera 1-7, the drone's camera"),
    ("y n d", "answer the question (on the map only while one waits)"),
    ("h / p", "heatmap on/off / pause or resume"),
    ("up / down (command line)", "recall earlier commands, refused ones too; Tab or right arrow accepts a completion"),
    ("pasting several lines", "each line is one command, run in order"),
    ("while help, the legend or a dialog is open", "the clock stands still, so no question runs out unseen"),
    ("? / F1", "this help;  ctrl+p: command palette;  ctrl+q or ctrl+c: quit (asks first during a mission)"),
)


def help_table() -> Table:
    """Commands and keys as one table."""
    table = Table(show_header=True, header_style="bold", expand=True, box=None, pad_edge=False)
    table.add_column("command or key", ratio=3, no_wrap=False)
    table.add_column("what it does", ratio=2)
    for cmd, what in COMMAND_HELP:
        table.add_row(Text(cmd, style="bold cyan"), Text(what))
    table.add_row("", "")
    for key, what in KEY_HELP:
        table.add_row(Text(key, style="bold yellow"), Text(what))
    return table


class PageScreen(ModalScreen[None]):
    """A scrolling page over the console, a bold title above its body, closed by its bindings."""

    DEFAULT_CSS = """
    PageScreen { align: center middle; }
    PageScreen > VerticalScroll { width: 96%; height: 90%; border: round $accent; padding: 0 1; background: $surface; }
    """

    def __init__(self, title: str, body: Table | Text) -> None:
        super().__init__()
        self._title = title
        self._body = body

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Static(Text(self._title, style="bold"))
            yield Static(self._body)

    def action_dismiss(self) -> None:  # type: ignore[override]
        self.dismiss(None)


class HelpScreen(PageScreen):
    """Every command and key."""

    BINDINGS = [Binding("escape,q,question_mark,f1", "dismiss", "close")]
    DEFAULT_CSS = "HelpScreen > VerticalScroll { max-width: 120; }"

    def __init__(self) -> None:
        super().__init__("HARPS console: help (Esc closes)", help_table())


def legend_text(scenario: Scenario) -> Text:
    """Every glyph and colour the map draws, with the scenario's own regions."""
    text = Text()

    def row(glyph: str, style: str, meaning: str) -> None:
        text.append(f" {glyph:<9}", style=style)
        text.append(f" {meaning}\n")

    row("↑↗→↘↓↙←↖", "bold bright_magenta", "the drone, pointing where it flies")
    row("·", "magenta", "the drone's path so far")
    row("∙∙∙◎", "bright_white", "the move under way and its destination (named in the telemetry)")
    row("┼ ─│╱╲", "grey85", "roads and their intersections")
    row("1-7", "bright_cyan", "cameras; the one shown beside the map is highlighted")
    row(":::", "bright_cyan", "that camera's field of view, out to its range")
    row("•··•  Pond", "yellow", "your sketches and their labels")
    row("+··+", "dark_orange", "the sketch being drawn")
    row("✛", "black on white", "the map cursor (Esc on the command line; arrows move it)")
    row("•  ◆", "bright_red", "the target's true path and position: after the mission, and in replay's truth view")
    text.append("\n Belief heatmap, background colour, from unlikely to the likeliest cell:\n ")
    for colour in HEAT_COLORS:
        text.append("  ", style=f"on {colour}")
    text.append("  (cells below 2% of the likeliest are left clear)\n\n Terrain:\n")
    for region in scenario.regions:
        row(visible(region.texture) * 3, _style_or_plain(region.color), visible(region.name))
    return text


def _style_or_plain(colour: str) -> str:
    """A scenario's colour as a style, or none when Rich cannot read it (the legend still shows)."""
    try:
        Style.parse(colour)
    except StyleSyntaxError:
        return ""
    return colour


class LegendScreen(PageScreen):
    """What every glyph and colour on the map means."""

    BINDINGS = [Binding("escape,q,l", "dismiss", "close")]
    DEFAULT_CSS = "LegendScreen > VerticalScroll { max-width: 100; }"

    def __init__(self, scenario: Scenario) -> None:
        super().__init__("Map legend (Esc closes)", legend_text(scenario))


class ConfirmQuitScreen(ModalScreen[bool]):
    """Ask before a key or a command ends a running mission: only y ends it; n, Esc and Enter keep
    flying (an Enter typed ahead, meant for the command line, must not end a trial)."""

    BINDINGS = [
        Binding("y", "answer(True)", "end the mission"),
        Binding("n,escape,enter", "answer(False)", "keep flying"),
    ]
    DEFAULT_CSS = """
    ConfirmQuitScreen { align: center middle; }
    ConfirmQuitScreen > Vertical { width: 56; height: auto; border: heavy $warning; padding: 1 2;
                                   background: $surface; }
    """

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(Text("End the mission now?", style="bold"))
            yield Static(
                Text(
                    "\nThe trial is logged as stopped and the console closes.\n\n"
                    "[y] end it    [n] / Esc / Enter keep flying"
                )
            )

    def action_answer(self, end: bool) -> None:
        self.dismiss(end)


class ResultScreen(ModalScreen[str]):
    """The mission's outcome and figures, beside the map (which now shows the target's true path).
    Enter goes on to the questionnaire (until it is done); q quits."""

    BINDINGS = [Binding("enter,space", "questionnaire", "questionnaire"), Binding("q", "leave", "quit")]
    DEFAULT_CSS = """
    ResultScreen { align: right middle; background: $background 20%; }
    ResultScreen > Vertical { width: 50; height: auto; border: double $accent; padding: 0 1; background: $surface; }
    """

    def __init__(self, ended: TrialEnded, figures: MissionFigures, log_path: str, survey_done: bool = False) -> None:
        super().__init__()
        self.ended, self.figures, self.log_path, self.survey_done = ended, figures, log_path, survey_done

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(result_text(self.ended, self.figures, self.log_path, self.survey_done))

    def action_questionnaire(self) -> None:
        if not self.survey_done:
            self.dismiss("survey")

    def action_leave(self) -> None:
        self.dismiss("quit")


def _share(right: int, of: int) -> str:
    return f"{right} of {of} right ({100 * right / of:.0f}%)" if of else "none"


def result_text(ended: TrialEnded, f: MissionFigures, log_path: str, survey_done: bool) -> Text:
    """The summary: how the mission ended, what was flown, asked, answered and said, and how often
    the operator was right (judged on the truth when each answer or statement was about)."""
    text = Text()
    if ended.captured:
        text.append(f"TARGET CAPTURED after {ended.t:.0f} s\n", style="bold green")
    else:
        why = {"timeout": "the flight time ran out", "stopped": "the session was stopped"}.get(
            ended.reason, ended.reason
        )
        text.append(f"Not captured: {visible(why)} ({ended.t:.0f} s)\n", style="bold red")
        if f.first_seen_s is None:
            text.append("The drone never saw the target: the search did not find it.\n")
        else:
            text.append(f"The drone first saw the target at {f.first_seen_s:.0f} s, and lost it.\n")
    text.append("The map shows the target's true path ", style="dim")
    text.append("•", style="bold bright_red")
    text.append(" over the drone's ·\n\n", style="dim")
    text.append(f"flown      {f.distance_m:,.0f} m, {ended.decisions} decisions\n")
    ends = ", ".join(f"{n} {outcome_phrase(o)}" for o, n in f.outcomes) or "none"
    text.append(f"questions  {f.questions} asked: {ends}\n")
    answered = sum(n for o, n in f.outcomes if o in ("yes", "no"))
    text.append(f"answers    {_share(f.right_answers, answered)}\n")
    text.append(f"statements {f.statements}, {_share(f.right_statements, f.statements)}\n")
    text.append(f"sketches   {f.sketches}\n\n")
    text.append(f"Log: {visible(log_path)}\n", style="dim")
    if survey_done:
        text.append("Questionnaire saved. [q] quit", style="bold")
    else:
        text.append("[Enter] questionnaire (14 items)   [q] quit", style="bold")
    return text


class SurveyScreen(Screen[list[tuple[SurveyItem, float | None]]]):
    """RTLX then MDMT, one item at a time: type 0-7 (or na where allowed) and Enter."""

    DEFAULT_CSS = """
    SurveyScreen { align: center middle; }
    SurveyScreen > Vertical { width: 80%; max-width: 90; height: auto; border: round $accent; padding: 1 2; }
    SurveyScreen #survey-error { color: $error; }
    """

    def __init__(self) -> None:
        super().__init__()
        self.answers: list[tuple[SurveyItem, float | None]] = []

    @property
    def item(self) -> SurveyItem:
        return SURVEY_ITEMS[len(self.answers)]

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(id="survey-title")
            yield Static(id="survey-item")
            yield Input(placeholder=f"0-{SCALE_MAX}", highlighter=VisibleHighlighter(), id="survey-input")
            yield Static(id="survey-error")

    def on_mount(self) -> None:
        self._show()
        self.query_one("#survey-input", Input).focus()

    def _show(self) -> None:
        item = self.item
        title = "Workload (RTLX)" if item.instrument == "rtlx" else "Trust in the robot (MDMT)"
        self.query_one("#survey-title", Static).update(
            Text(f"{title}: item {len(self.answers) + 1} of {len(SURVEY_ITEMS)}", style="bold")
        )
        scale = f"0 = {item.low} ... {SCALE_MAX} = {item.high}" + ("; na = not applicable" if item.allows_na else "")
        self.query_one("#survey-item", Static).update(Text(f"\n{item.text}\n{scale}\n"))
        self.query_one("#survey-input", Input).placeholder = f"0-{SCALE_MAX}" + (" or na" if item.allows_na else "")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if len(self.answers) >= len(SURVEY_ITEMS):
            return  # a second Enter after the last item, before the screen has closed
        error = self.query_one("#survey-error", Static)
        try:
            value = parse_rating(event.value, self.item)
        except RatingError as exc:
            error.update(Text(visible(str(exc))))
            self.app.notify(str(exc), severity="warning", markup=False)
            return  # the typed text stays for correcting
        error.update("")
        self.answers.append((self.item, value))
        event.input.value = ""
        if len(self.answers) == len(SURVEY_ITEMS):
            self.dismiss(self.answers)
        else:
            self._show()
