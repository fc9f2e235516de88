"""Snapshots of the console (pytest-textual-snapshot): the main screen at 80x24 and 160x50, the
help and the questionnaire. Seeds, the clock and the log start are fixed; the planner's wall
time is hidden and the cursor does not blink, so the pictures only change when the console does.
Update them with ``pytest tests/harps_tui/test_snapshots.py --snapshot-update`` after a
deliberate change, and look at the report before committing."""

from __future__ import annotations

from pathlib import Path

from harps.console.widgets import CommandLine
from tests.support.console_apps import console_app, type_line


async def _steady(pilot) -> None:
    app = pilot.app
    app.query_one(CommandLine).cursor_blink = False
    await pilot.pause()
    await type_line(pilot, "sketch Pond 215,330 300,300 330,230 240,190")
    await type_line(pilot, "target is not north of Pond")
    app.step_seconds(12)
    await type_line(pilot, "cam 2")
    await pilot.pause()


def test_main_screen_80x24(snap_compare, tmp_path: Path) -> None:
    assert snap_compare(console_app(tmp_path / "a.mcap"), terminal_size=(80, 24), run_before=_steady)


def test_below_80x24_a_notice_replaces_the_layout(snap_compare, tmp_path: Path) -> None:
    assert snap_compare(console_app(tmp_path / "s.mcap"), terminal_size=(60, 20), run_before=_steady)


def test_main_screen_160x50(snap_compare, tmp_path: Path) -> None:
    assert snap_compare(console_app(tmp_path / "b.mcap"), terminal_size=(160, 50), run_before=_steady)


def test_help_screen(snap_compare, tmp_path: Path) -> None:
    async def run_before(pilot) -> None:
        pilot.app.query_one(CommandLine).cursor_blink = False
        await pilot.pause()
        await type_line(pilot, "help")

    assert snap_compare(console_app(tmp_path / "c.mcap"), terminal_size=(120, 40), run_before=run_before)


def test_survey_screen(snap_compare, tmp_path: Path) -> None:
    async def run_before(pilot) -> None:
        app = pilot.app
        app.query_one(CommandLine).cursor_blink = False
        await pilot.pause()
        app.step_seconds(25)
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        for value in ("3", "2", "4", "1", "3", "2", "5"):
            await type_line(pilot, value)
        app.screen.query_one("#survey-input").cursor_blink = False
        await pilot.pause()

    assert snap_compare(
        console_app(tmp_path / "d.mcap", flight_time_s=20), terminal_size=(100, 30), run_before=run_before
    )


def test_end_of_mission_summary_over_the_truth(snap_compare, tmp_path: Path, monkeypatch) -> None:
    async def run_before(pilot) -> None:
        await _steady(pilot)
        pilot.app.step_seconds(60)
        await pilot.pause()

    monkeypatch.chdir(tmp_path)  # the summary shows the log's path: a relative one is the same every run
    app = console_app(Path("e.mcap"), flight_time_s=60)
    assert snap_compare(app, terminal_size=(120, 40), run_before=run_before)
