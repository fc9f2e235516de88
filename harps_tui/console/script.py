"""Scripted trials (``harps script SCRIPT``): a keyboard-driven trial from a text script, run headless.

The script drives the real console (the same app, keys and command line an operator uses) on
a manual clock, so the trial is deterministic for a seed and its MCAP file is the one a live
session would write. One instruction per line; ``#`` starts a comment:

====================================  =====================================================
``seed N`` / ``mode M``               session seed and mode (before anything else; the
                                      command line's ``--seed`` wins)
``type TEXT``                         type TEXT into the command line (replacing what it
                                      holds) and press Enter
``keys K1 K2 ...``                    press keys (Textual key names: ``escape``, ``space``,
                                      ``up``, ``enter``, ``y``, ``3``, ...)
``click X Y``                         click the map at X, Y metres (the cell holding that
                                      point): the cursor moves there, and while a sketch
                                      is being drawn the click adds a vertex
``wait S``                            let S simulated seconds pass
``until end [S]``                     run until the trial ends (at most S more seconds)
``answer POLICY [delay=S]``           from now on answer every question S simulated seconds
                                      after it is asked (default 2): ``yes``, ``no``,
                                      ``dontknow``, ``truth`` (what the true target says),
                                      ``truth accuracy=P`` (right with probability P), or
                                      ``never`` (let it time out, the default)
``survey V1 V2 ... V14``              the questionnaire's 14 answers (0-7, ``na`` for MDMT)
====================================  =====================================================

Answers are typed as ``y``, ``n`` or ``d`` into the command line, like an operator would.
A script that does not reach the end of the trial leaves it "stopped" when the script ends.
SIGTERM and SIGHUP stop the script after the simulated second under way, end the trial as
"stopped" and finish the log; the exit code is 128 + the signal's number.
"""

from __future__ import annotations

import math
import shlex
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harps.core.domain.scenario import Scenario
from harps.core.errors import HarpsError
from harps.core.mission.modes import Mode, as_mode
from harps.core.mission.trial import TrialSpec

if TYPE_CHECKING:  # the app imports Textual, which only running a script needs
    from textual.pilot import Pilot

    from harps.console.app import HarpsApp

POLICIES = ("yes", "no", "dontknow", "truth", "never")
SCRIPT_SIZE = (160, 50)
"""Terminal size the script runs in (the layout only affects what is drawn, not the trial)."""


class ScriptError(HarpsError):
    """A script line that cannot be run; the message names the line."""


@dataclass(frozen=True)
class Step:
    """One instruction."""

    line: int
    verb: str
    args: tuple[str, ...]


@dataclass
class Script:
    """A parsed script."""

    steps: list[Step]
    seed: int | None = None
    mode: Mode = "both"
    path: str = "<script>"


@dataclass
class AnswerPolicy:
    """How the scripted operator answers questions."""

    kind: str = "never"
    delay_s: float = 2.0
    accuracy: float = 1.0
    answered: set[tuple[int, float]] = field(default_factory=set)


def _number(text: str, step: Step, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ScriptError(f"line {step.line}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise ScriptError(f"line {step.line}: {what} must be a finite number, got {text!r}")
    return value


def parse_script(text: str, path: str = "<script>") -> Script:
    """The script's instructions; :class:`ScriptError` naming the first bad line."""
    script = Script([], path=path)
    started = False
    for number, raw in enumerate(text.splitlines(), start=1):
        step = _script_step(number, raw)
        if step is None:
            continue
        verb = step.verb
        if verb in ("seed", "mode"):
            if started:
                raise ScriptError(f"line {number}: '{verb}' must come before the first instruction")
            _set_up(script, step)
            continue
        started = True
        check = _INSTRUCTION_CHECKS.get(verb)
        if check is None:
            raise ScriptError(
                f"line {number}: unknown instruction {verb!r}; use type, keys, click, wait, until, answer or survey"
            )
        check(step)
        script.steps.append(step)
    return script


def _script_step(number: int, raw: str) -> Step | None:
    """Line ``number`` as an instruction (verb and arguments, unchecked); None for a blank or comment line."""
    line = raw.split("#", 1)[0].strip() if not raw.lstrip().startswith("type ") else raw.strip()
    if not line or line.startswith("#"):
        return None
    verb, _, rest = line.partition(" ")
    verb = verb.casefold()
    try:
        args = (rest,) if verb == "type" else tuple(shlex.split(rest))
    except ValueError as exc:  # an unbalanced quote
        raise ScriptError(f"line {number}: {exc}") from None
    return Step(number, verb, args)


def _set_up(script: Script, step: Step) -> None:
    """A ``seed`` or ``mode`` line, into the script's settings."""
    number, verb = step.line, step.verb
    if len(step.args) != 1:
        raise ScriptError(f"line {number}: '{verb}' takes one value")
    if verb == "seed":
        if not (step.args[0].isascii() and step.args[0].isdecimal() and len(step.args[0]) <= 12):
            raise ScriptError(f"line {number}: seed must be a whole number, got {step.args[0]!r}")
        script.seed = int(step.args[0])
    else:
        try:
            script.mode = as_mode(step.args[0])
        except HarpsError as exc:
            raise ScriptError(f"line {number}: {exc}") from None


def _check_type(step: Step) -> None:
    if not step.args[0].strip():
        raise ScriptError(f"line {step.line}: 'type' needs the text to type")


def _check_keys(step: Step) -> None:
    if not step.args:
        raise ScriptError(f"line {step.line}: 'keys' needs at least one key name")


def _check_click(step: Step) -> None:
    if len(step.args) != 2:
        raise ScriptError(f"line {step.line}: 'click X Y' takes a map point in metres, e.g. 'click 150 300'")
    for value in step.args:
        _number(value, step, "click")


def _check_wait(step: Step) -> None:
    if len(step.args) != 1 or _number(step.args[0], step, "wait") < 0:
        raise ScriptError(f"line {step.line}: 'wait S' takes one non-negative number of simulated seconds")


def _check_until(step: Step) -> None:
    if not step.args or step.args[0] != "end" or len(step.args) > 2:
        raise ScriptError(f"line {step.line}: write 'until end' or 'until end S'")
    if len(step.args) == 2:
        _number(step.args[1], step, "until end S")


def _check_answer(step: Step) -> None:
    if not step.args or step.args[0] not in POLICIES:
        raise ScriptError(f"line {step.line}: answer policy must be one of {', '.join(POLICIES)}")
    for option in step.args[1:]:
        key, _, value = option.partition("=")
        if key not in ("delay", "accuracy") or not value:
            raise ScriptError(f"line {step.line}: unknown answer option {option!r}; use delay=S or accuracy=P")
        _number(value, step, key)


def _check_survey(step: Step) -> None:
    if len(step.args) != 14:
        raise ScriptError(f"line {step.line}: 'survey' takes the 14 answers (6 RTLX, 8 MDMT), got {len(step.args)}")


_INSTRUCTION_CHECKS: dict[str, Callable[[Step], None]] = {
    "type": _check_type,
    "keys": _check_keys,
    "click": _check_click,
    "wait": _check_wait,
    "until": _check_until,
    "answer": _check_answer,
    "survey": _check_survey,
}
"""Each instruction's check of its arguments (a :class:`ScriptError` naming the line)."""


class ScriptRunner:
    """Runs a script against a headless console."""

    def __init__(self, script: Script, app: HarpsApp, seed: int, stop: threading.Event | None = None) -> None:
        self.script = script
        self.app = app
        self.stop = stop or threading.Event()
        """Set to stop the script after the simulated second under way (a stop signal)."""
        self.policy = AnswerPolicy()
        self.rng = np.random.default_rng([seed, 0x5C])

    async def run(self, pilot: Pilot[object]) -> None:
        await pilot.pause()
        for step in self.script.steps:
            if self.stop.is_set():
                break
            await getattr(self, f"_do_{step.verb}")(pilot, step)
        await pilot.pause()

    async def _type(self, pilot: Pilot[object], text: str) -> None:
        from harps.console.widgets import CommandLine

        command = self.app.query_one(CommandLine)
        if not command.has_focus:
            command.focus()
            await pilot.pause()
        command.value = ""
        await self._send_keys(pilot, [*text, "enter"])

    async def _send_keys(self, pilot: Pilot[object], keys: list[str]) -> None:
        """Press the keys in order and wait until the console has handled them.

        Pilot.press waits for idle after every key (about 0.1 s each). The clock is manual, so
        nothing but these keys happens meanwhile: characters typed into an input are queued
        together, and the console is let settle after any other key (which may move focus).
        """
        from textual import events
        from textual.keys import _character_to_key
        from textual.widgets import Input

        for key in keys:
            printable = len(key) == 1
            event = events.Key(
                key if not printable or key.isalnum() else _character_to_key(key), key if printable else None
            )
            self.app.post_message(event)
            if not (printable and isinstance(self.app.focused, Input)):
                await pilot.pause()
        await pilot.pause()

    async def _do_type(self, pilot: Pilot[object], step: Step) -> None:
        await self._type(pilot, step.args[0])

    async def _do_keys(self, pilot: Pilot[object], step: Step) -> None:
        await self._send_keys(pilot, list(step.args))

    async def _do_click(self, pilot: Pilot[object], step: Step) -> None:
        from harps.console.widgets import MapView

        x, y = float(step.args[0]), float(step.args[1])
        area = self.app.live.scenario.area
        if not (0 <= x <= area.width and 0 <= y <= area.height):
            raise ScriptError(f"line {step.line}: {x:g}, {y:g} is off the map (0..{area.width:g} x 0..{area.height:g})")
        view = self.app.query_one(MapView)
        size = view.canvas_size
        c, r = self.app.painter.projection(size.width, size.height).cell(x, y)
        await pilot.click(MapView, offset=(c + 1, r + 1))  # the content starts inside the border
        await pilot.pause()

    async def _do_wait(self, pilot: Pilot[object], step: Step) -> None:
        await self._run_for(pilot, float(step.args[0]))

    async def _do_until(self, pilot: Pilot[object], step: Step) -> None:
        limit = float(step.args[1]) if len(step.args) == 2 else float("inf")
        await self._run_for(pilot, limit)

    async def _do_answer(self, pilot: Pilot[object], step: Step) -> None:
        options = dict(o.split("=", 1) for o in step.args[1:])
        self.policy = AnswerPolicy(step.args[0], float(options.get("delay", 2.0)), float(options.get("accuracy", 1.0)))

    async def _do_survey(self, pilot: Pilot[object], step: Step) -> None:
        from harps.console.screens import SurveyScreen

        if not self.app.live.finished:
            raise ScriptError(f"line {step.line}: the survey comes after the trial: add 'until end' before it")
        await pilot.pause()
        if not isinstance(self.app.screen, SurveyScreen):
            await self._send_keys(pilot, ["enter"])  # the result screen -> the questionnaire
        for value in step.args:
            await self._send_keys(pilot, [*value, "enter"])
        if not self.app.live.survey_done:
            raise ScriptError(f"line {step.line}: the survey refused an answer; use 0-7 (na only for MDMT items)")

    async def _run_for(self, pilot: Pilot[object], seconds: float) -> None:
        live = self.app.live
        end = live.t + seconds
        while not live.finished and live.t < end - 1e-9 and not self.stop.is_set():
            self.app.step_seconds(1)
            await self._maybe_answer(pilot)
        await pilot.pause()

    async def _maybe_answer(self, pilot: Pilot[object]) -> None:
        policy, live = self.policy, self.app.live
        pending = live.pending
        if pending is None or policy.kind == "never":
            return
        qid, _, asked = pending
        if (qid, asked) in policy.answered or live.t - asked < policy.delay_s:
            return
        policy.answered.add((qid, asked))
        if policy.kind == "truth":
            yes = live.session.question_truth(qid) >= 0.5
            if self.rng.random() >= policy.accuracy:
                yes = not yes
            key = "y" if yes else "n"
        else:
            key = {"yes": "y", "no": "n", "dontknow": "d"}[policy.kind]
        from harps.console.widgets import MapView

        if isinstance(self.app.focused, MapView):
            await self._send_keys(pilot, [key])  # the map's shortcut; focus stays where the script left it
        else:
            await self._type(pilot, key)


def play_script(
    script: Script, scenario: Scenario, spec: TrialSpec, path: Path, stop: threading.Event
) -> dict[str, Any]:
    """Play ``script`` on the console that :func:`~harps.console.app.create_app` builds, headless on
    a manual clock, logging to ``path``; the session's summary with ``file`` and ``survey``.
    A script that cannot be followed raises :class:`ScriptError`; ``stop`` ends the trial as
    "stopped" after the simulated second under way."""
    from harps.console.app import create_app

    failure: list[BaseException] = []
    app = create_app(scenario, spec, path, clock="manual")
    runner = ScriptRunner(script, app, spec.seed, stop)

    async def autopilot(pilot: Pilot[object]) -> None:
        try:
            await runner.run(pilot)
        except BaseException as exc:
            failure.append(exc)
        finally:
            app.live.close()
            app.exit()

    try:
        app.run(headless=True, size=SCRIPT_SIZE, auto_pilot=autopilot)
    finally:
        app.live.close()
    if failure:
        raise failure[0]
    return {**app.live.session.summary(), "file": str(path), "survey": app.live.survey_done}
