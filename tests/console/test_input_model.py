"""Where every key goes: one mode at a time (COMMAND, MAP, ANSWER), shown in the status bar and
the key-hint footer; every submitted line its own command whatever the arrival rate; a click
points without taking the keyboard; focus that survives a resize; Esc+digit as a camera."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from textual import events

from harps.analysis.session_log import load_session
from harps.console.app import HarpsApp
from harps.console.widgets import CommandLine, MapView
from tests.support.console_apps import console_app, type_line

POND = "sketch Pond 215,330 300,300 330,230 240,190"


def commands(app: HarpsApp) -> pd.DataFrame:
    app.live.close()
    frame: pd.DataFrame = load_session(app.live.log_path)["harps/command"]
    return frame


def footer(app: HarpsApp) -> str:
    return str(app.query_one("#keys").render())


def status(app: HarpsApp) -> str:
    return str(app.query_one("#status").render())


async def _until_asked(app: HarpsApp, pilot) -> None:
    for _ in range(200):
        app.step_seconds(1)
        if app.live.pending is not None:
            break
    await pilot.pause()
    assert app.live.pending is not None


async def test_the_mode_is_shown_in_the_footer_and_the_status_bar(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        assert footer(app).startswith(" COMMAND ")
        assert "Esc map keys" in footer(app)
        assert "keys: COMMAND" in status(app)
        await type_line(pilot, POND)
        await pilot.press("escape")
        assert isinstance(app.focused, MapView)
        assert footer(app).startswith(" MAP ")
        assert "y yes" not in footer(app)  # no question: no answer keys offered
        await _until_asked(app, pilot)
        assert footer(app).startswith(" ANSWER ")
        assert "y yes" in footer(app)
        assert "QUESTION WAITING" in status(app)
        await pilot.press("escape")
        assert isinstance(app.focused, CommandLine)
        assert "y/n/d Enter answer" in footer(app)


async def test_lines_typed_ahead_in_one_burst_are_each_their_own_command(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        keys = []
        for line in ("cam 2", "cam 3", "cam 99", "cam 4"):  # one refused among them
            keys += [("space" if ch == " " else ch) for ch in line] + ["enter"]
        await pilot.press(*keys)
        await pilot.pause()
        assert app.query_one(CommandLine).value == ""  # the refused one did not stay to swallow cam 4
        assert app.live.camera == 4
    logged = commands(app)
    assert logged["text"].tolist() == ["cam 2", "cam 3", "cam 99", "cam 4"]
    assert logged["accepted"].tolist() == [True, True, False, True]


async def test_a_paste_of_several_lines_is_one_command_per_line_in_order(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        command = app.query_one(CommandLine)
        command.post_message(events.Paste("cam 2\r\ncam 3\n\ncam 5"))
        await pilot.pause()
        await pilot.pause()
        assert command.value == ""
        command.post_message(events.Paste("target is"))  # within one line: typed, not run
        await pilot.pause()
        assert command.value == "target is"
    assert commands(app)["text"].tolist() == ["cam 2", "cam 3", "cam 5"]


async def test_a_click_on_the_map_points_but_keeps_the_keyboard_on_the_command_line(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        await _until_asked(app, pilot)
        await pilot.click(MapView, offset=(10, 5))
        assert isinstance(app.focused, CommandLine)
        await type_line(pilot, "target is near Pond")  # the n of "near" answers nothing
        assert app.live.pending is not None
    logged = commands(app)
    assert logged["text"].tolist() == [POND, "target is near Pond"]
    answers = load_session(app.live.log_path).get("harps/answer")
    assert answers is None or "no" not in answers["answer"].tolist()


async def test_a_key_the_map_does_not_bind_goes_to_the_command_line(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("escape")
        assert isinstance(app.focused, MapView)
        await pilot.press("t", "a", "r")  # not a shortcut: the start of a command
        assert isinstance(app.focused, CommandLine)
        assert app.query_one(CommandLine).value == "tar"
        await pilot.press("escape", "n")  # no question waits: n is not an answer, it is typed
        assert isinstance(app.focused, CommandLine)
        assert app.query_one(CommandLine).value == "tarn"
        await pilot.press("escape", "2")  # a shortcut: camera 2, the map keeps the keyboard
        assert isinstance(app.focused, MapView)
        assert app.live.camera == 2


async def test_esc_and_a_digit_in_one_read_switch_the_camera(tmp_path: Path) -> None:
    """Textual parses ESC 2 arriving together as the glyph ™: it is camera 2, not a character."""
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        command = app.query_one(CommandLine)
        command.post_message(events.Key("™", "™"))
        await pilot.pause()
        await pilot.pause()
        assert app.live.camera == 2
        assert command.value == ""
        assert "™" not in command.value


async def test_the_keyboard_comes_back_to_the_command_line_after_the_terminal_shrinks(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.resize_terminal(60, 20)
        await pilot.pause()
        assert app.main_screen.has_class("-too-small")
        await pilot.resize_terminal(120, 40)
        await pilot.pause()
        await pilot.pause()
        assert isinstance(app.focused, CommandLine)
        await type_line(pilot, "cam 5")
        assert app.live.camera == 5


async def test_tab_completes_on_the_command_line_and_keeps_the_keyboard_there(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        await pilot.press(*"target is north of P")
        await pilot.pause()
        await pilot.press("tab")
        assert isinstance(app.focused, CommandLine)
        assert app.query_one(CommandLine).value == "target is north of Pond"


async def test_an_overlay_holds_the_clock_so_no_question_runs_out_unseen(tmp_path: Path) -> None:
    from harps.console.screens import HelpScreen

    app = console_app(tmp_path / "s.mcap", clock="wall", speed=32)
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("f1")
        for _ in range(200):  # a step under way finishes first (seconds on a loaded machine)
            await pilot.pause(0.05)
            if isinstance(app.screen, HelpScreen) and not app._stepping:
                break
        assert isinstance(app.screen, HelpScreen)
        held = app.live.t
        await pilot.pause(0.6)
        assert app.live.t == held
        await pilot.press("escape")
        for _ in range(300):  # the clock runs again (its first step may take seconds on a loaded machine)
            await pilot.pause(0.1)
            if app.live.t > held:
                break
        assert app.live.t > held


async def test_every_way_to_quit_asks_first_and_enter_keeps_flying(tmp_path: Path) -> None:
    from harps.console.screens import ConfirmQuitScreen

    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, "quit")
        assert isinstance(app.screen, ConfirmQuitScreen)
        await pilot.press("enter")  # an Enter typed ahead for the command line does not end the trial
        assert not isinstance(app.screen, ConfirmQuitScreen)
        assert app.is_running
        await app.action_quit()  # the command palette's "Quit the application"
        await pilot.pause()
        assert isinstance(app.screen, ConfirmQuitScreen)
        await pilot.press("escape")
        assert app.is_running
        assert not app.live.recorder.closed


async def test_a_burst_queued_at_once_on_the_command_line_stays_one_command_per_enter(tmp_path: Path) -> None:
    """Every key of the burst is in the line's queue before the first is handled, as when a
    terminal delivers one read: each Enter must still end its own line."""
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        command = app.query_one(CommandLine)
        for ch in "cam 3\rcam 99\rcam 5\r":
            key = "enter" if ch == "\r" else ("space" if ch == " " else ch)
            command.post_message(events.Key(key, None if ch == "\r" else ch))
        for _ in range(10):
            await pilot.pause()
        assert command.value == ""
        assert app.live.camera == 5
    assert commands(app)["text"].tolist() == ["cam 3", "cam 99", "cam 5"]
