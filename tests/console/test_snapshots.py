"""Snapshots of the console (pytest-textual-snapshot): the main screen at 80x24 and 160x50, the
key-hint footer in each mode, the help, the questionnaire and the end of a mission.

Most render a recorded view (:mod:`tests.support.recorded_views`) on a console that never
steps, so only a change of the console repaints them, not a change of the planner or the filter;
one, the live main screen, plays the seeded session end to end. The planner's wall time is
hidden and the cursor does not blink. Update them with ``pytest tests/console/test_snapshots.py
--snapshot-update`` after a deliberate change, and look at the report before committing."""

from __future__ import annotations

from pathlib import Path

from harps.console.widgets import CommandLine
from tests.support.console_apps import console_app, type_line
from tests.support.recorded_views import recorded_app


async def _recorded(pilot) -> None:
    """Show the recorded view as it stands: no step, no typing."""
    pilot.app.query_one(CommandLine).cursor_blink = False
    await pilot.pause()
    pilot.app.refresh_views()
    await pilot.pause()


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
    assert snap_compare(recorded_app(tmp_path / "a.mcap", "steady"), terminal_size=(80, 24), run_before=_recorded)


def test_below_80x24_a_notice_replaces_the_layout(snap_compare, tmp_path: Path) -> None:
    assert snap_compare(recorded_app(tmp_path / "s.mcap", "steady"), terminal_size=(60, 20), run_before=_recorded)


def test_main_screen_160x50(snap_compare, tmp_path: Path) -> None:
    assert snap_compare(recorded_app(tmp_path / "b.mcap", "steady"), terminal_size=(160, 50), run_before=_recorded)


def test_the_live_main_screen_end_to_end(snap_compare, tmp_path: Path) -> None:
    """The one snapshot of the live path: the seeded session played, typed and stepped."""
    assert snap_compare(console_app(tmp_path / "live.mcap"), terminal_size=(120, 40), run_before=_steady)


def test_the_map_mode_footer(snap_compare, tmp_path: Path) -> None:
    """No question waiting, the map with the keyboard: its shortcuts, and no answer keys."""
    import dataclasses

    async def run_before(pilot) -> None:
        live = pilot.app.live
        live._view = dataclasses.replace(live._view, pending=None, question_expires=None)
        await _recorded(pilot)
        await pilot.press("escape")
        await pilot.pause()

    assert snap_compare(recorded_app(tmp_path / "m.mcap", "steady"), terminal_size=(120, 40), run_before=run_before)


def test_the_answer_mode_footer(snap_compare, tmp_path: Path) -> None:
    """A question waiting, the map with the keyboard: the answer keys are offered."""
    import dataclasses

    async def run_before(pilot) -> None:
        live = pilot.app.live
        live._view = dataclasses.replace(
            live._view, pending=(1, "Is the target North of Pond?", live._view.t), question_expires=live._view.t + 9
        )
        await _recorded(pilot)
        await pilot.press("escape")
        await pilot.pause()

    assert snap_compare(recorded_app(tmp_path / "q.mcap", "steady"), terminal_size=(120, 40), run_before=run_before)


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
    monkeypatch.chdir(tmp_path)  # the summary shows the log's path: a relative one is the same every run
    app = recorded_app(Path("e.mcap"), "mission-over", flight_time_s=60)
    assert snap_compare(app, terminal_size=(120, 40), run_before=_recorded)


def test_the_recorded_views_have_every_field_of_todays_view() -> None:
    """A field added to the console's view needs the fixtures recorded again
    (``python -m tests.support.recorded_views``), or the snapshots would draw a stale view."""
    import dataclasses

    from harps.console.controller import ConsoleView
    from tests.support.recorded_views import load_view

    for name in ("steady", "mission-over"):
        assert set(vars(load_view(name))) == {f.name for f in dataclasses.fields(ConsoleView)}, name


def test_a_miss_says_whether_the_target_was_ever_seen() -> None:
    import dataclasses

    from harps.console.screens import result_text
    from tests.support.recorded_views import load_view

    view = load_view("mission-over")
    assert view.ended is not None
    never = result_text(view.ended, dataclasses.replace(view.figures, first_seen_s=None), "x.mcap", False).plain
    assert "never saw the target" in never
    seen = result_text(view.ended, dataclasses.replace(view.figures, first_seen_s=41.6), "x.mcap", False).plain
    assert "first saw the target at 42 s, and lost it" in seen
