"""Operator input at the real console: is any line merged, lost or misrouted?

Run: ``python -m benchmarks.console_keys [--sizes 120x40,80x24] [--scenarios paste,type,...] [--seed 1] [--json]
[--keep-logs DIR]``. All scenarios at both sizes take about 11 minutes.

At each terminal size, each scenario starts a fresh ``harps --seed N --log-dir TMP --speed 1
--mode both`` in a pseudo-terminal, waits for the first decision (``fly to``), sends keys as an
operator (or a terminal) would, quits (Ctrl+Q, then ``y`` in the quit dialog), and reads the
session log: every line the console ran, and every map shortcut, is a ``/harps/command`` row.
The rows are compared with the lines the script sent, in order.

Scenarios (the lines are distinct, and none is a part of another, so each can be found again):

- ``paste``: 200 commands in bursts of 10, two consoles: ``paste/bracketed`` (each burst one
  bracketed paste, ESC[200~ ... ESC[201~, its lines separated by ``\\r`` and ``\\n`` in turn, then
  Enter), and ``paste/plain`` (each burst one write, every line ended by ``\\r``). Camera
  switches in many spellings (``Cam 3``, ``camera 03``), the heatmap, the clock (``Pause`` then
  ``Resume``, ``speed 1x``), and one refused command per burst (``cam 99``: refusals are logged too).
- ``type``: 40 of those lines typed at 20 ms per key (each key its own write).
- ``answer``: three sketches drawn first (typed slowly, each confirmed, left out of the figures:
  the robot asks about sketches), then, when the robot asks (``ROBOT ASKS`` on the screen),
  ``y\\r`` three times in one write; up to 4 questions or 240 s. The share of those questions
  answered ``yes`` is reported.
- ``click``: an SGR mouse click on the map (left of the screen, a few rows down), then a line typed.
- ``resize``: the terminal shrunk to 60x20 and back (TIOCSWINSZ and SIGWINCH), then lines typed.
- ``escdigit``: Esc and a digit in one write (``\\x1b2``, as a terminal sends Alt+2 or a fast
  Esc 2 over SSH) and Esc, 0.3 s, digit: each should be logged as the map shortcut ``cam D``
  (or a camera switch to D), Enter between them goes back to the command line.
- ``quitburst``: Ctrl+Q after the first 1000 lines of a 3000-line plain burst (written as fast as
  the console reads); the seconds until the quit dialog is drawn (or the console exits), at most 60.

Figures per scenario and size: ``sent`` lines; ``logged`` command rows; ``intact`` sent lines
logged exactly as sent; ``merged`` rows that join a sent line with more (other lines, fragments);
``lost`` sent lines no row holds whole; ``misrouted`` rows holding no sent line (fragments, map
shortcuts the script did not mean, a line logged twice) and answers logged without a command;
``order_ok``, the intact lines were logged in the order sent. A sent line found only inside
merged rows is neither intact nor lost (``absorbed`` in the JSON; a refused row stays in the
command line, so the rows that grow from it are not counted twice). The JSON also has the first
few merged and misrouted rows, and ``--keep-logs`` keeps every session's log for a closer look.

Exit code 0 whatever the console did, 1 when the harness itself failed (a console that never
started, a log that cannot be read), 2 for bad arguments. With ``--json`` stdout is one JSON line
and the table goes to stderr. Nothing is written to the repository: logs go to a temporary folder.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root: the test helpers live in tests/

from harps.cli.arguments import EXIT_FAILURE, OneLineParser, non_negative_int, typed
from tests.support.pseudo_terminal import PseudoTerminal

SCENARIOS = ("paste", "type", "answer", "click", "resize", "escdigit", "quitburst")
DEFAULT_SIZES = "120x40,80x24"
CAMERAS = 7
"""Cameras of the embedded scenario (``cam 1`` .. ``cam 7`` are accepted)."""
PASTE_LINES, BURST = 200, 10
TYPED_LINES = 40
KEY_S = 0.02
"""Seconds between typed keys."""
QUESTIONS, ANSWER_WINDOW_S = 4, 240.0
"""The answer scenario ends after this many questions or this many seconds."""
ANSWER_BURST = b"y\r" * 3
SKETCHES = (
    "sketch Pond 215,330 300,300 330,230 240,190",
    "sketch Mill 600,600 700,600 700,700 600,700",
    "sketch Barn 60,820 160,820 160,920 60,920",
)
"""Drawn before the answer scenario, so the robot has more to ask than whether the target is on a road."""
QUIT_BURST_LINES, QUIT_AFTER_LINE, QUIT_TIMEOUT_S = 3000, 1000, 60.0
SMALL = (60, 20)
EXAMPLES = 3
"""Merged and misrouted rows shown per scenario."""
START_TIMEOUT_S = 180.0
"""First start on a cold numba cache compiles the planner."""
ASKING = re.compile(rb"ROBOT ASKS|keys: \w+\b +Q")
"""The question panel, or the status line's QUESTION WAITING (cut to ``QUESTI…`` at 80 columns)."""
IDLE = re.compile(rb"No question pending|keys: \w+\b *(?=[^ Q])")
"""The question panel with no question, or a status line that ends without QUESTION WAITING."""
QUIT_DIALOG = b"End the mission now?"
ANSI = re.compile(rb"\x1b\[[0-9;?<>=]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[@-Z\\-_]")
MAP_SHORTCUTS = frozenset({"y", "n", "d", "heatmap", "legend", "toggle", "undo", *(f"cam {i}" for i in range(10))})
"""What the map's single keys log (``harps.console.widgets.MapView``): no sent line is one of these."""
ANSWER_WORDS = frozenset({"y", "yes", "n", "no", "d", "dk", "don't know", "dont know"})


class HarnessError(Exception):
    """The benchmark could not measure (the console did not start, its log is unreadable)."""


# -- the lines sent ------------------------------------------------------------------------------


def _spellings(word: str) -> list[str]:
    """``word`` in every mix of upper and lower case but all lower: Title and UPPER first."""
    mixed = [
        "".join(c.upper() if mask >> i & 1 else c for i, c in enumerate(word)) for mask in range(1, 2 ** len(word))
    ]
    return list(dict.fromkeys([word.capitalize(), word.upper(), *mixed]))


def vocabulary() -> dict[str, list[str]]:
    """Distinct command lines by kind, none of them a map shortcut's text and none inside another.

    The console folds a command word's case and reads ``03`` as 3, so every spelling is the same
    command, and each can be told apart in the log.
    """
    cams = [
        f"{verb} {zeros}{n}" for zeros in ("", "0", "00") for verb in _spellings("cam") for n in range(1, CAMERAS + 1)
    ]
    cams += [f"cam {zeros}{n}" for zeros in ("0", "00") for n in range(1, CAMERAS + 1)]
    cams += [
        f"{verb} {zeros}{n}"
        for verb in ("camera", "Camera", "CAMERA")
        for zeros in ("", "0")
        for n in range(1, CAMERAS + 1)
    ]
    speeds = [
        f"{verb} {number}" for number in ("1x", "1.0x", "01x", "1.00x") for verb in ["speed", *_spellings("speed")]
    ]
    return {
        "cam": [line for line in cams if line not in MAP_SHORTCUTS],
        "heatmap": _spellings("heatmap"),
        "speed": speeds,
        "pause": _spellings("pause"),
        "resume": _spellings("resume"),
        "refused": [f"{verb} {n}" for verb in ("cam", "Cam", "CAM") for n in range(99, 79, -1)],
    }


BURST_PLAN = ("cam", "cam", "heatmap", "cam", "refused", "cam", "speed", "pause", "resume", "cam")
"""One burst of 10: a refused line in the middle, Pause right before Resume (the clock keeps running)."""


def command_lines(count: int) -> list[str]:
    """``count`` distinct lines (at most 200 are all distinct), bursts of :data:`BURST_PLAN`."""
    words = vocabulary()
    used: Counter[str] = Counter()
    lines = []
    for k in range(count):
        kind = BURST_PLAN[k % len(BURST_PLAN)]
        choices = words[kind]
        lines.append(choices[used[kind] % len(choices)])
        used[kind] += 1
    return lines


# -- the comparison ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tally:
    """What became of the lines sent (see the module's docstring)."""

    sent: int
    logged: int
    intact: int
    merged: int
    lost: int
    misrouted: int
    order_ok: bool
    absorbed: int = 0
    """Sent lines found only inside merged rows."""
    duplicates: int = 0
    """Rows repeating a sent line already logged as often as it was sent (part of misrouted)."""
    merged_examples: tuple[str, ...] = ()
    """The first few merged rows, as logged."""
    misrouted_examples: tuple[str, ...] = ()
    """The first few rows holding no sent line, as logged."""


def _lcs_length(a: Sequence[str], b: Sequence[str]) -> int:
    """Length of the longest common subsequence of ``a`` and ``b``."""
    previous = [0] * (len(b) + 1)
    for x in a:
        current = [0]
        for j, y in enumerate(b):
            current.append(previous[j] + 1 if x == y else max(previous[j + 1], current[j]))
        previous = current
    return previous[-1]


Row = tuple[str, bool, float]
"""A logged command: (text, accepted, t), t the simulated second it was carried out."""
RESUBMIT_S = 2.0
"""A refused row logged again within this many simulated seconds is the same text submitted again
(several Enter keys read before the first was handled), not new lines."""


def compare(sent: Sequence[str], logged: Sequence[Row]) -> Tally:
    """Count what became of the lines ``sent`` (in order) from the command rows ``logged`` (in log order).

    A row equal to a sent line is that line, intact (once per time it was sent; a further row is
    a duplicate, misrouted). Any other row holding a sent line is merged; the sent lines in it
    are absorbed, each at most as often as it was sent, counting only the lines new in the row: a
    refused row stays in the command line, so a row that starts with the refused row before it
    holds that row's lines again, and the same refused row again within :data:`RESUBMIT_S` is a
    resubmission. A row holding no sent line is misrouted.
    """
    wanted = Counter(sent)
    finder = re.compile("|".join(re.escape(line) for line in sorted(wanted, key=len, reverse=True))) if wanted else None
    exact: list[str] = []
    inside: Counter[str] = Counter()
    merged_rows: list[str] = []
    misrouted_rows: list[str] = []
    previous: Row | None = None
    before: Counter[str] = Counter()
    """The sent lines in the previous row."""
    for text, accepted, t in logged:
        found = Counter() if finder is None else Counter(finder.findall(text))
        if text in wanted:
            exact.append(text)
        elif not found:
            misrouted_rows.append(text)
        else:
            merged_rows.append(text)
            inside.update(found - before if _grows_from(text, t, previous) else found)
        previous, before = (text, accepted, t), found
    seen = Counter(exact)
    intact = sum(min(n, seen[line]) for line, n in wanted.items())
    duplicates = sum(max(0, seen[line] - n) for line, n in wanted.items())
    absorbed = sum(min(n - min(n, seen[line]), inside[line]) for line, n in wanted.items())
    return Tally(
        sent=len(sent),
        logged=len(logged),
        intact=intact,
        merged=len(merged_rows),
        lost=len(sent) - intact - absorbed,
        misrouted=len(misrouted_rows) + duplicates,
        order_ok=_lcs_length(list(sent), exact) == intact,
        absorbed=absorbed,
        duplicates=duplicates,
        merged_examples=tuple(_shorten(text) for text in merged_rows[:EXAMPLES]),
        misrouted_examples=tuple(_shorten(text) for text in misrouted_rows[:EXAMPLES]),
    )


def _grows_from(text: str, t: float, previous: Row | None) -> bool:
    """Whether a row is the refused row before it (which stayed in the command line) with more
    typed after it, or that row submitted again at once."""
    if previous is None or previous[1]:
        return False
    if text == previous[0]:
        return t - previous[2] < RESUBMIT_S
    return text.startswith(previous[0])


def _shorten(text: str, most: int = 60) -> str:
    return text if len(text) <= most else f"{text[: most - 12]}...({len(text)} chars)"


# -- the console in a pseudo-terminal ------------------------------------------------------------


def harps_argv(seed: int, logs: str) -> list[str]:
    """The console's command line; without COLUMNS and LINES, so it follows the terminal's size."""
    script = Path(sys.executable).with_name("harps")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "harps"]
    options = ["--seed", str(seed), "--log-dir", logs, "--speed", "1", "--mode", "both"]
    return ["env", "-u", "COLUMNS", "-u", "LINES", *command, *options]


class Console:
    """A live console on a pseudo-terminal, with guarded writes and waits (each has a timeout)."""

    def __init__(self, seed: int, logs: str, columns: int, rows: int) -> None:
        self.logs = Path(logs)
        self.columns, self.rows = columns, rows
        self.term = PseudoTerminal(harps_argv(seed, logs), logs, columns, rows)
        started = time.perf_counter()
        if not self.term.wait_for(b"fly to", START_TIMEOUT_S):
            tail = ANSI.sub(b"", self.term.since(0.0))[-300:]
            self.term.close()
            raise HarnessError(f"the console did not start within {START_TIMEOUT_S:.0f} s: {tail!r}")
        self.start_s = time.perf_counter() - started
        time.sleep(0.5)

    @property
    def alive(self) -> bool:
        return self.term.proc.poll() is None

    def write(self, data: bytes, timeout: float = 30.0) -> None:
        """Write all of ``data``; HarnessError if the console does not read it within ``timeout``."""
        problem: list[BaseException] = []

        def run() -> None:
            try:
                _write_all(self.term.master, data)
            except OSError as exc:
                problem.append(exc)

        writer = threading.Thread(target=run, daemon=True)
        writer.start()
        writer.join(timeout)
        if writer.is_alive():
            raise HarnessError(f"the console read no input for {timeout:.0f} s")
        if problem and self.alive:
            raise HarnessError(f"writing to the console failed: {problem[0]}")

    def type(self, line: str, enter: bool = True) -> None:
        """Type ``line`` one key at a time, :data:`KEY_S` apart (and Enter)."""
        for ch in line + ("\r" if enter else ""):
            self.write(ch.encode())
            time.sleep(KEY_S)

    def click(self, column: int, row: int) -> None:
        """An SGR mouse click (press, release) at the 1-based cell ``column``, ``row``."""
        self.write(f"\x1b[<0;{column};{row}M".encode())
        time.sleep(0.05)
        self.write(f"\x1b[<0;{column};{row}m".encode())

    def resize(self, columns: int, rows: int) -> None:
        fcntl.ioctl(self.term.master, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
        if self.alive:
            self.term.proc.send_signal(signal.SIGWINCH)

    def screen_since(self, t0: float) -> bytes:
        """What the console drew since ``t0`` (perf_counter), escape sequences removed."""
        return ANSI.sub(b"", self.term.since(t0))

    def wait_for(self, found: Callable[[bytes], bool], since: float, timeout: float) -> bool:
        """Wait until ``found`` is true of the screen output since ``since`` (the last 3 s of it)."""
        end = time.perf_counter() + timeout
        while time.perf_counter() < end and self.alive:
            if found(self.screen_since(max(since, time.perf_counter() - 3.0))):
                return True
            time.sleep(0.1)
        return False

    def trial_over(self) -> bool:
        return b"questionnaire" in self.screen_since(0.0)

    def quit(self, dialog_timeout: float = 30.0) -> int | None:
        """Ctrl+Q, ``y`` in the quit dialog, and the exit code (None: it had to be hung up)."""
        if self.alive:
            t0 = time.perf_counter()
            self.write(b"\x11")
            self.wait_for(_shows(QUIT_DIALOG), t0, dialog_timeout)
            if self.alive:
                self.write(b"y")
        return self.wait_exit(60.0)

    def wait_exit(self, timeout: float) -> int | None:
        try:
            return self.term.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def close(self) -> None:
        """Hang up the console if it still runs (it finishes its log), kill it if it does not go."""
        self.term.close()

    def log(self) -> Path:
        """The session's log file."""
        logs = sorted(self.logs.glob("session-*.mcap"))
        if len(logs) != 1:
            raise HarnessError(f"expected one session log in {self.logs}, found {len(logs)}")
        return logs[0]

    def frames(self) -> dict[str, Any]:
        """The session log's frames (``load_session``)."""
        from harps.analysis.session_log import load_session

        log = self.log()
        try:
            return dict(load_session(log))
        except Exception as exc:
            raise HarnessError(f"the session log cannot be read: {type(exc).__name__}: {exc}") from exc


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


# -- the scenarios -------------------------------------------------------------------------------


@dataclass
class Sent:
    """What a scenario sent, and what it measured on the way."""

    lines: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)
    setup: list[str] = field(default_factory=list)
    """Lines typed to set the scenario up: left out of the comparison."""


def _bursts(lines: list[str]) -> Iterator[tuple[int, list[str]]]:
    for k in range(0, len(lines), BURST):
        yield k // BURST, lines[k : k + BURST]


def paste_bracketed(console: Console) -> Sent:
    lines = command_lines(PASTE_LINES)
    for k, burst in _bursts(lines):
        separator = "\r" if k % 2 == 0 else "\n"
        console.write(b"\x1b[200~" + separator.join(burst).encode() + b"\x1b[201~")
        time.sleep(0.3)
        console.write(b"\r")  # the last line, as a person presses Enter after a paste
        time.sleep(0.7)
    return Sent(lines, {"separators": "\\r and \\n in turn"})


def paste_plain(console: Console) -> Sent:
    lines = command_lines(PASTE_LINES)
    for _, burst in _bursts(lines):
        console.write("".join(line + "\r" for line in burst).encode())
        time.sleep(1.0)
    return Sent(lines)


def type_lines(console: Console) -> Sent:
    lines = command_lines(TYPED_LINES)
    for line in lines:
        console.type(line)
    return Sent(lines)


def answer(console: Console) -> Sent:
    """Sketches first, then a ``y\\r`` burst to each question the robot asks (one burst per question)."""
    sent = Sent()
    for line in SKETCHES:
        t0 = time.perf_counter()
        for ch in line:  # slowly, and each confirmed: the setup is not what is measured
            console.write(ch.encode())
            time.sleep(0.05)
        console.write(b"\r")
        if console.wait_for(_shows(f"sketch '{line.split()[1]}' added".encode()), t0, 15.0):  # the reply
            sent.setup.append(line)
        console.write(b"\x15")  # Ctrl+U: a refused line stays in the command line; clear it
        time.sleep(0.5)
    sent.extra["sketches"] = len(sent.setup)
    bursts = 0
    end = time.perf_counter() + ANSWER_WINDOW_S
    mark = time.perf_counter()
    while bursts < QUESTIONS and console.alive:
        left = end - time.perf_counter()
        if left <= 0 or not console.wait_for(lambda out: _asking(out) is True, mark, left):
            break
        time.sleep(0.3)  # the operator reads the question
        console.write(ANSWER_BURST)
        sent.lines += ["y"] * ANSWER_BURST.count(b"\r")
        bursts += 1
        burst_at = time.perf_counter()
        console.wait_for(lambda out: _asking(out) is False, burst_at + 0.5, 25.0)  # answered, or its window closed
        mark = time.perf_counter()
    sent.extra["questions_answered_to"] = bursts
    return sent


def _shows(text: bytes) -> Callable[[bytes], bool]:
    """A test of screen output: does it hold ``text``?"""
    return lambda screen: text in screen


def _asking(screen: bytes) -> bool | None:
    """Whether the latest question marker on ``screen`` says a question is open (None: no marker)."""
    asking = [m.start() for m in ASKING.finditer(screen)]
    idle = [m.start() for m in IDLE.finditer(screen)]
    if not asking and not idle:
        return None
    return max(asking, default=-1) > max(idle, default=-1)


def click(console: Console) -> Sent:
    lines = command_lines(6)
    for k, line in enumerate(lines):
        console.click(console.columns // 4 + 2 * k, 6 + k)  # inside the map, never twice on one cell
        time.sleep(0.3)
        console.type(line)
        time.sleep(1.2)
    return Sent(lines)


def resize(console: Console) -> Sent:
    lines = command_lines(10)
    for k in range(0, len(lines), 2):
        console.resize(*SMALL)
        time.sleep(1.0)
        console.resize(console.columns, console.rows)
        time.sleep(1.0)
        for line in lines[k : k + 2]:
            console.type(line)
        time.sleep(0.5)
    return Sent(lines)


def escdigit(console: Console) -> Sent:
    """Esc+digit in one write, and Esc, 0.3 s, digit, in turn; Enter between them (an empty
    command line ignores it; on the map it goes back to the command line)."""
    sent = Sent()
    for k, digit in enumerate("234567"):
        if k % 2 == 0:
            console.write(b"\x1b" + digit.encode())
        else:
            console.write(b"\x1b")
            time.sleep(0.3)
            console.write(digit.encode())
        sent.lines.append(f"cam {digit}")
        time.sleep(1.0)
        console.write(b"\r")
        time.sleep(0.5)
    sent.extra["variants"] = "one write: cam 2, 4, 6; Esc, 0.3 s, digit: cam 3, 5, 7"
    return sent


def quitburst(console: Console) -> Sent:
    """Ctrl+Q after line :data:`QUIT_AFTER_LINE` of a plain burst written as fast as it is read."""
    cycle = command_lines(PASTE_LINES)
    lines = [cycle[k % len(cycle)] for k in range(QUIT_BURST_LINES)]
    pressed: list[float] = []

    def burst() -> None:
        try:
            for k in range(0, len(lines), BURST):
                if k == QUIT_AFTER_LINE:
                    pressed.append(time.perf_counter())
                    _write_all(console.term.master, b"\x11")
                _write_all(console.term.master, "".join(line + "\r" for line in lines[k : k + BURST]).encode())
        except OSError:
            pass  # the console exited (the burst's Enter confirms the dialog): the rest goes nowhere

    writer = threading.Thread(target=burst, daemon=True)
    writer.start()
    end = time.perf_counter() + QUIT_TIMEOUT_S + 120.0
    while not pressed and writer.is_alive() and time.perf_counter() < end:
        time.sleep(0.01)
    if not pressed:
        raise HarnessError("the console did not read the first lines of the burst")
    t0 = pressed[0]
    shown = console.wait_for(_shows(QUIT_DIALOG), t0, QUIT_TIMEOUT_S)
    seen = time.perf_counter()
    exited = console.wait_exit(0.0) is not None
    drawn = console.term.first_arrival(QUIT_DIALOG, t0)  # the frame that drew the dialog, if in one piece
    dialog_s = None if not (shown or exited) else (drawn if shown and drawn is not None else seen) - t0
    writer.join(60.0)
    return Sent(
        [],
        {
            "burst_lines": QUIT_BURST_LINES,
            "ctrl_q_after_line": QUIT_AFTER_LINE,
            "quit_dialog_s": None if dialog_s is None else round(dialog_s, 2),
            "quit_by": "timeout" if dialog_s is None else ("exit" if exited and not shown else "dialog"),
            "burst_written": not writer.is_alive(),
        },
    )


DRIVERS: dict[str, list[tuple[str, Callable[[Console], Sent]]]] = {
    "paste": [("paste/bracketed", paste_bracketed), ("paste/plain", paste_plain)],
    "type": [("type", type_lines)],
    "answer": [("answer", answer)],
    "click": [("click", click)],
    "resize": [("resize", resize)],
    "escdigit": [("escdigit", escdigit)],
    "quitburst": [("quitburst", quitburst)],
}


# -- one scenario, end to end --------------------------------------------------------------------


def _rows(frames: dict[str, Any]) -> list[Row]:
    commands = frames.get("harps/command")
    if commands is None:
        raise HarnessError("the session log has no /harps/command channel")
    columns = (commands["text"].tolist(), commands["accepted"].tolist(), commands.index.tolist())
    return [(str(text), bool(ok), float(t)) for text, ok, t in zip(*columns, strict=True)]


def _without(rows: list[Row], setup: list[str]) -> list[Row]:
    """``rows`` less the first row of each setup line."""
    left = Counter(setup)
    kept = []
    for row in rows:
        if left[row[0]] > 0:
            left[row[0]] -= 1
        else:
            kept.append(row)
    return kept


def _answers(frames: dict[str, Any]) -> Counter[str]:
    answers = frames.get("harps/answer")
    return Counter() if answers is None else Counter(str(a) for a in answers["answer"].tolist())


def _rowless_answers(rows: list[Row], outcomes: Counter[str]) -> int:
    """Answers given (yes, no, don't know) beyond the accepted answer rows: no command explains them."""
    typed = sum(1 for text, ok, _ in rows if ok and " ".join(text.split()).casefold() in ANSWER_WORDS)
    return max(0, outcomes["yes"] + outcomes["no"] + outcomes["dont_know"] - typed)


def _camera_rescue(tally: Tally, sent: list[str], rows: list[Row], frames: dict[str, Any]) -> Tally:
    """escdigit: a lost ``cam D`` whose camera switch was logged without that command counts as intact."""
    cameras = frames.get("harps/camera")
    switched: Counter[int] = Counter() if cameras is None else Counter(int(c) for c in cameras["camera"].tolist())
    commanded = Counter(text for text, ok, _ in rows if ok)
    rescued = 0
    for line, n in Counter(sent).items():
        digit = int(line.split()[1])
        rescued += max(0, min(n - commanded[line], switched[digit] - commanded[line]))
    rescued = min(rescued, tally.lost)
    return replace(tally, intact=tally.intact + rescued, lost=tally.lost - rescued)


def _figures(name: str, sent: Sent, frames: dict[str, Any]) -> dict[str, Any]:
    rows = _without(_rows(frames), sent.setup)
    outcomes = _answers(frames)
    figures: dict[str, Any] = {"logged": len(rows)}
    if name != "quitburst":
        tally = compare(sent.lines, rows)
        if name == "escdigit":
            tally = _camera_rescue(tally, sent.lines, rows, frames)
        figures |= asdict(tally)
        figures["misrouted"] += _rowless_answers(rows, outcomes)
        typed_yes = sum(1 for t, ok, _ in rows if ok and t == "y") if "y" in sent.lines else 0
        given = sum(outcomes[o] for o in ("yes", "no", "dont_know"))
        figures["answers_not_typed"] = max(0, given - min(typed_yes, outcomes["yes"]))
    if name == "answer":
        questions = frames.get("harps/question")
        asked = sent.extra.get("questions_answered_to", 0)
        figures["questions_logged"] = 0 if questions is None else len(questions)
        figures["answered_yes"] = outcomes["yes"]
        figures["answered_share"] = None if not asked else round(min(outcomes["yes"], asked) / asked, 3)
    figures["answer_outcomes"] = dict(outcomes)
    return figures


def _finish_quit(console: Console) -> int | None:
    """After the quit burst: confirm the dialog if the burst's own Enter did not, and wait for the exit."""
    code = console.wait_exit(10.0)
    if code is None and console.alive:
        console.write(b"y")
        code = console.wait_exit(60.0)
    return code


def run_scenario(
    name: str, drive: Callable[[Console], Sent], seed: int, columns: int, rows: int, keep: Path | None = None
) -> dict[str, Any]:
    """A fresh console at ``columns`` x ``rows``, driven by ``drive``, quit, and its log compared
    (and copied into ``keep``, when given)."""
    result: dict[str, Any] = {"size": f"{columns}x{rows}", "scenario": name}
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="harps-keys-") as logs:
        console = Console(seed, logs, columns, rows)
        try:
            result["start_s"] = round(console.start_s, 1)
            sent = drive(console)
            alive_after = console.alive
            time.sleep(2.0)  # lines queued behind a planning step are carried out
            result["trial_over"] = console.trial_over()
            exit_code = console.quit() if name != "quitburst" else _finish_quit(console)
            result["console_exit"] = exit_code
            result["console_alive_after_keys"] = alive_after
        finally:
            console.close()
        result |= sent.extra
        result |= _figures(name, sent, console.frames())
        if keep is not None:
            copy = keep / f"console-keys-{columns}x{rows}-{name.replace('/', '-')}.mcap"
            shutil.copyfile(console.log(), copy)
            result["log"] = str(copy)
    result["seconds"] = round(time.perf_counter() - started, 1)
    return result


# -- the report ----------------------------------------------------------------------------------


COLUMNS = ("size", "scenario", "sent", "logged", "intact", "merged", "lost", "misrouted", "order_ok")


def _note(row: dict[str, Any]) -> str:
    if "error" in row:
        return f"HARNESS FAILED: {row['error']}"
    notes = []
    if row["scenario"] == "answer":
        share = row.get("answered_share")
        asked = row.get("questions_answered_to", 0)
        notes.append(
            f"answered yes {row.get('answered_yes', 0)} of {asked} questions"
            + ("" if share is None else f" ({100 * share:.0f}%)")
            + f", {row.get('questions_logged', 0)} asked in all"
        )
    if row["scenario"] == "quitburst":
        when = row.get("quit_dialog_s")
        notes.append(
            f"Ctrl+Q after line {row['ctrl_q_after_line']} of {row['burst_lines']}: "
            + (f"no dialog within {QUIT_TIMEOUT_S:.0f} s" if when is None else f"{row['quit_by']} after {when:.1f} s")
        )
    if row.get("absorbed"):
        notes.append(f"{row['absorbed']} sent lines only inside merged rows")
    if row.get("answers_not_typed"):
        notes.append(f"{row['answers_not_typed']} answers not typed")
    if row.get("trial_over"):
        notes.append("the trial ended during the scenario")
    if row.get("console_alive_after_keys") is False:
        notes.append("the console exited during the keys")
    if row.get("console_exit") is None:
        notes.append("the console did not exit on quit: hung up")
    elif row["console_exit"] != 0:
        notes.append(f"console exit code {row['console_exit']}")
    return "; ".join(notes)


def _examples(row: dict[str, Any]) -> str:
    parts = [
        f"{kind} e.g. " + ", ".join(repr(text) for text in row[f"{kind}_examples"])
        for kind in ("merged", "misrouted")
        if row.get(f"{kind}_examples")
    ]
    return "" if not parts else " " * 10 + "; ".join(parts)


def table(results: list[dict[str, Any]]) -> str:
    widths = (7, 15, 5, 6, 6, 6, 5, 9, 8)
    lines = [
        "  ".join(f"{c:>{w}}" if i > 1 else f"{c:<{w}}" for i, (c, w) in enumerate(zip(COLUMNS, widths, strict=True)))
    ]
    for row in results:
        cells = []
        for i, (column, width) in enumerate(zip(COLUMNS, widths, strict=True)):
            value = row.get(column)
            text = "-" if value is None else ("yes" if value is True else "NO" if value is False else str(value))
            cells.append(f"{text:<{width}}" if i < 2 else f"{text:>{width}}")
        lines.append("  ".join(cells) + "  " + _note(row))
        if _examples(row):
            lines.append(_examples(row))
    return "\n".join(lines)


# -- the command line ----------------------------------------------------------------------------


def _sizes(text: str) -> list[tuple[int, int]]:
    sizes = []
    for item in text.split(","):
        columns, x, rows = item.strip().lower().partition("x")
        if not x:
            raise ValueError(item)
        sizes.append((int(columns), int(rows)))
    return list(dict.fromkeys(sizes))


terminal_sizes = typed(
    _sizes,
    lambda sizes: bool(sizes) and all(40 <= c <= 500 and 12 <= r <= 200 for c, r in sizes),
    "terminal sizes COLUMNSxROWS separated by commas, each from 40x12 to 500x200, e.g. 120x40,80x24",
)


def _names(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",")]
    if not names or any(name not in SCENARIOS for name in names):
        raise ValueError(text)
    return list(dict.fromkeys(names))


scenario_names = typed(_names, bool, f"scenarios among {', '.join(SCENARIOS)} separated by commas")


def _folder(text: str) -> Path:
    if not os.path.isdir(text):
        raise ValueError(text)
    return Path(text)


writable_folder = typed(_folder, lambda path: os.access(path, os.W_OK), "an existing folder that can be written to")


def parse_arguments(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = OneLineParser(
        prog="console_keys", description="Operator input at the real console: merged, lost or misrouted lines."
    )
    parser.add_argument("--sizes", type=terminal_sizes, default=_sizes(DEFAULT_SIZES), help=f"default {DEFAULT_SIZES}")
    parser.add_argument(
        "--scenarios",
        type=scenario_names,
        default=list(SCENARIOS),
        help=f"default all: {','.join(SCENARIOS)}",
    )
    parser.add_argument("--seed", type=non_negative_int, default=1, help="the console's seed (default 1)")
    parser.add_argument("--json", action="store_true", help="one JSON line on stdout (the table goes to stderr)")
    parser.add_argument(
        "--keep-logs",
        type=writable_folder,
        default=None,
        metavar="DIR",
        help="copy each session's log into DIR (default: none is kept)",
    )
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> None:
    args = parse_arguments(argv)
    started = time.perf_counter()
    results: list[dict[str, Any]] = []
    out = sys.stderr if args.json else sys.stdout
    try:
        for columns, rows in args.sizes:
            for scenario in args.scenarios:
                for name, drive in DRIVERS[scenario]:
                    try:
                        results.append(run_scenario(name, drive, args.seed, columns, rows, args.keep_logs))
                    except HarnessError as exc:
                        results.append({"size": f"{columns}x{rows}", "scenario": name, "error": str(exc)})
                    print(
                        f"  done {columns}x{rows} {name}: {_note(results[-1]) or 'measured'}",
                        file=sys.stderr,
                        flush=True,
                    )
    except KeyboardInterrupt:
        print("console_keys: interrupted", file=sys.stderr)
        sys.exit(EXIT_FAILURE)
    seconds = time.perf_counter() - started
    print(f"console keys, seed {args.seed}, {len(results)} consoles in {seconds:.0f} s", file=out)
    print(table(results), file=out, flush=True)
    if args.json:
        sizes = [f"{c}x{r}" for c, r in args.sizes]
        summary = {"benchmark": "console_keys", "seed": args.seed, "sizes": sizes, "scenarios": args.scenarios}
        print(json.dumps({**summary, "seconds": round(seconds, 1), "results": results}), flush=True)
    if any("error" in row for row in results):
        sys.exit(EXIT_FAILURE)


if __name__ == "__main__":
    main()
