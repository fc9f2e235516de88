"""Pilot tests of the console: each interaction as an operator does it, checked on the session
state, on the screen and on the logged messages."""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path

import pandas as pd
from textual.widgets import Input, Static

from harps.analysis.session_log import load_session
from harps.console.screens import ConfirmQuitScreen, HelpScreen, LegendScreen, ResultScreen, SurveyScreen
from harps.console.widgets import CommandLine, MapView
from harps.core.mission.events import Event
from tests.support.console_apps import console_app, type_line

POND = "sketch Pond 215,330 300,300 330,230 240,190"


def frames(app) -> dict[str, pd.DataFrame]:
    app.live.close()
    return load_session(app.live.log_path)


async def test_the_command_line_has_focus_and_sketches_by_command(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        assert isinstance(app.focused, CommandLine)
        await type_line(pilot, POND)
        assert app.live.labels == ("Pond",)
        assert app.query_one(CommandLine).value == ""  # accepted: cleared
        assert "sketch 'Pond' added (4 vertices)" in str(app.query_one("#reply").render())
        await type_line(pilot, "v 110 610")
        await type_line(pilot, "v 270 640")
        await type_line(pilot, "v 300 560")
        await type_line(pilot, "undo")
        await type_line(pilot, "v 120 470")
        await type_line(pilot, "done Woods impassable")
        app.step_seconds(3)
        await pilot.pause()
    f = frames(app)
    assert f["harps/sketch"]["label"].tolist() == ["Pond", "Woods"]
    assert f["harps/sketch"]["speed_factor"].iloc[1] == 0.0
    assert f["harps/command"]["text"].tolist()[-1] == "done Woods impassable"


async def test_sketch_by_map_cursor(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("escape")
        view = app.query_one(MapView)
        assert app.focused is view
        start = view.cursor
        await pilot.press("space", "right", "right", "right", "right", "space", "down", "down", "space")
        assert len(app.live.draft) == 3
        assert view.cursor == (start[0] + 4, start[1] + 2)
        proj = app.painter.projection(*view.canvas_size)
        assert app.live.draft[0] == tuple(round(v) for v in proj.point(*start))
        await pilot.press("enter")  # finish: the command line asks for the label
        command = app.query_one(CommandLine)
        assert isinstance(app.focused, CommandLine)
        assert command.value == "done "
        await type_line(pilot, "Field")
        assert app.live.labels == ("Field",)
        assert not app.live.draft
    f = frames(app)
    assert f["harps/command"]["text"].str.startswith("v ").sum() == 3
    assert f["harps/sketch"]["vertices"].iloc[0]


async def test_a_bug_is_shown_as_an_internal_error_not_a_refusal(tmp_path: Path, monkeypatch) -> None:
    """Only a HarpsError is a refusal; any other exception is reported as a bug, and the trial goes on."""
    app = console_app(tmp_path / "bug.mcap")

    def broken(command: object) -> tuple[str, list[Event]]:
        raise ZeroDivisionError("a bug")

    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, "target is nort of Pond")  # a refusal first: a warning, as ever
        monkeypatch.setattr(app.live, "_carry_out", broken)
        command = app.query_one(CommandLine)
        command.value = ""
        await type_line(pilot, "cam 2")
        notes = list(app._notifications)
        assert notes[0].severity == "warning"
        assert notes[0].title == "target is nort of Pond"
        assert notes[-1].severity == "error"
        assert notes[-1].title == "internal error"
        assert "ZeroDivisionError: a bug" in notes[-1].message
        assert "please report" in notes[-1].message
        monkeypatch.undo()
        command.value = ""
        await type_line(pilot, "cam 3")  # the console still works
        assert app.live.camera == 3
        assert not app.live.finished
    cmds = frames(app)["harps/command"]
    assert cmds["accepted"].tolist() == [False, False, True]
    assert "internal error" in cmds["reply"].tolist()[1]


async def test_a_refused_line_is_recalled_by_up_and_the_next_line_starts_clean(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        await type_line(pilot, "target is nort of Pond")
        command = app.query_one(CommandLine)
        assert command.value == ""  # the next line starts clean
        reply = app.query_one("#reply")
        assert reply.has_class("-error")
        assert "did you mean: north" in str(reply.render())
        assert any("did you mean: north" in n.message for n in app._notifications)
        await pilot.press("up")
        assert command.value == "target is nort of Pond"  # nothing entered is lost: Up recalls it
        command.value = ""
        await type_line(pilot, "target is not north of Pond")
        assert not reply.has_class("-error")
        assert "you said: Target is not North of Pond" in str(app.query_one("#feed").render())
        await pilot.press("up")
        assert command.value == "target is not north of Pond"  # history recall
        await pilot.press("up")
        assert command.value == "target is nort of Pond"
    f = frames(app)
    assert f["harps/statement"]["text"].tolist() == ["Target is not North of Pond"]
    cmds = f["harps/command"]
    assert cmds["accepted"].tolist() == [True, False, True]


async def test_question_answered_by_key_and_one_left_to_time_out(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    bells: list[float] = []
    app.bell = lambda: bells.append(app.live.t)  # type: ignore[method-assign]
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        await pilot.press("escape")
        for _ in range(120):
            app.step_seconds(1)
            if app.live.pending is not None:
                break
        await pilot.pause()
        panel = app.query_one("#question")
        assert "ROBOT ASKS" in str(panel.render())
        assert panel.has_class("-asking")
        assert len(bells) == 1  # the question arrived with a bell
        app.step_seconds(1)
        assert len(bells) == 1  # ... once, not every redraw
        window = app.live.scenario.questions.answer_window_s
        pending = app.live.pending
        assert pending is not None
        assert app.live.view.question_expires == pending[2] + window
        await pilot.press("y")
        assert app.live.pending is None
        app.refresh_views()
        assert not panel.has_class("-asking")
        for _ in range(120):  # the next question is not answered: its window closes with no answer
            app.step_seconds(1)
            if app.live.pending is not None:
                break
        asked = app.live.session.pending_question
        while app.live.session.pending_question == asked:
            app.step_seconds(1)
        await pilot.pause()
    answers = frames(app)["harps/answer"]
    assert answers["answer"].tolist()[:2] == ["yes", "no_answer"]


async def test_camera_switch_by_key_and_command_is_logged(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.press("escape", "3")
        assert app.live.camera == 3
        assert app.query_one("#camera").border_title == "cam 3: Farm"
        await pilot.press("colon")
        assert isinstance(app.focused, CommandLine)
        await type_line(pilot, "cam 0")
        assert app.query_one("#camera").border_title == "cam 0: Drone camera"
    cams = frames(app)["harps/camera"]
    assert cams["camera"].tolist() == [3, 0]
    assert cams["name"].tolist() == ["Farm", "Drone camera"]


async def test_pause_and_speed_on_the_wall_clock(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap", clock="wall", speed=20.0)
    async with app.run_test(size=(120, 40)) as pilot:
        for _ in range(1200):  # up to a minute: a cold numba cache makes the first decision slow
            await asyncio.sleep(0.05)
            if app.live.t >= 5:
                break
        assert app.live.t >= 5  # 20 simulated seconds per second
        await type_line(pilot, "pause")
        await pilot.pause(0.3)
        held = app.live.t
        await pilot.pause(0.5)
        assert app.live.t == held
        assert "PAUSED" in str(app.query_one("#status").render())
        await type_line(pilot, "speed 2")
        await type_line(pilot, "resume")
        assert app.live.speed == 2.0
        assert not app.live.paused
    texts = frames(app)["harps/command"]["text"].tolist()
    assert texts == ["pause", "speed 2", "resume"]


async def test_end_of_trial_result_then_survey_with_a_mistake(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap", flight_time_s=20)
    async with app.run_test(size=(120, 40)) as pilot:
        app.step_seconds(25)
        await pilot.pause()
        assert isinstance(app.screen, ResultScreen)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, SurveyScreen)
        for value in ["3", "1", "9"]:  # 9 is out of range: refused, kept for correcting
            await type_line(pilot, value)
        assert len(app.screen.answers) == 2
        assert "whole number from 0 (very low) to 7 (very high)" in str(app.screen.query_one("#survey-error").render())
        app.screen.query_one("#survey-input", Input).value = ""
        for value in ["4", "2", "3", "2", "5", "5", "6", "na", "5", "5", "4", "na"]:
            await type_line(pilot, value)
        assert app.live.survey_done
        assert isinstance(app.screen, ResultScreen)
        summary = str(app.screen.query_one(Static).render())
        assert "Questionnaire saved. [q] quit" in summary
        await pilot.press("enter")  # the questionnaire is done: Enter does nothing now
        assert isinstance(app.screen, ResultScreen)
        await pilot.press("q")
        for _ in range(100):
            await pilot.pause(0.05)
            if not app.is_running:
                break
        assert not app.is_running
    survey = frames(app)["harps/survey"]
    assert len(survey) == 14
    assert survey["value"].isna().sum() == 2
    assert survey["value"].tolist()[:3] == [3.0, 1.0, 4.0]


async def test_help_by_key_and_command_and_labels_shown_literally(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(120, 40)) as pilot:
        await type_line(pilot, "help")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)
        await pilot.press("escape", "question_mark")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("escape", "colon")
        await type_line(pilot, "sketch [b]Pond 215,330 300,300 330,230 240,190")
        assert "sketch [b]Pond added" in str(app.query_one("#feed").render())
        strips = "".join(s.text for s in app.query_one(MapView)._strips)
        assert "[b]Pond" in strips


async def test_layout_follows_resizes_even_under_the_help_screen(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        assert not app.main_screen.has_class("-compact")
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert app.main_screen.has_class("-compact")
        await type_line(pilot, "help")
        await pilot.resize_terminal(160, 50)
        await pilot.pause()
        assert not app.main_screen.has_class("-compact")
        assert not app.screen.has_class("-compact")


async def test_wide_characters_in_a_label_keep_the_map_rows_aligned(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        app.query_one(CommandLine).value = "sketch Big 池塘🌲 Cafe\u0301 115,630 400,600 430,530 140,490"  # pasted
        await pilot.press("enter")
        await pilot.pause()
        assert app.live.labels == ("Big 池塘🌲 Cafe\u0301",)
        view = app.query_one(MapView)
        assert {strip.cell_length for strip in view._strips} == {view.canvas_size.width}
        row = next(s.text for s in view._strips if "池" in s.text)
        assert "Big 池塘🌲 Café" in row  # the accent composed into one cell


class StepInProgress:
    """A thread holding the session's lock, as the clock's worker does while it plans, until released."""

    def __init__(self, app) -> None:
        self._release = threading.Event()
        held = threading.Event()

        def hold() -> None:
            with app.live.lock:
                held.set()
                self._release.wait(30)

        self._thread = threading.Thread(target=hold)
        self._thread.start()
        held.wait(5)

    def release(self) -> None:
        """End the step and wait for its thread."""
        self._release.set()
        self._thread.join()


async def test_lines_typed_during_a_step_queue_in_order_and_a_refused_one_is_recalled(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        step = StepInProgress(app)
        command = app.query_one(CommandLine)
        for line in (POND, "target is nort of Pond", "target is not north of Pond"):
            command.value = line
            await pilot.press("enter")
        assert command.value == ""
        assert not app.live.labels
        step.release()
        for _ in range(50):
            await pilot.pause(0.05)
            if not app._draining:
                break
        assert app.live.labels == ("Pond",)
        assert command.value == ""  # the line the operator types next is not overwritten
        await pilot.press("up", "up")
        assert command.value == "target is nort of Pond"  # refused after the step: recalled by Up
    f = frames(app)
    assert f["harps/command"]["text"].tolist() == [POND, "target is nort of Pond", "target is not north of Pond"]
    assert f["harps/command"]["accepted"].tolist() == [True, False, True]


async def test_map_keys_reach_the_app_as_typed_messages(tmp_path: Path) -> None:
    """Map shortcuts are Message classes, not in-band strings: the sequence the app receives."""
    app = console_app(tmp_path / "keys.mcap")
    posted: list[object] = []
    map_messages = (MapView.AddVertex, MapView.TogglePause, MapView.RunLine, MapView.ToCommandLine, MapView.Finish)

    def hook(message: object) -> None:  # called at every node a message bubbles through
        if isinstance(message, map_messages) and all(message is not m for m in posted):
            posted.append(message)

    async with app.run_test(size=(160, 50), message_hook=hook) as pilot:
        await pilot.press("escape")
        for key in ("space", "p", "h", "p", "colon"):
            await pilot.press(key)
        await pilot.pause()
        assert isinstance(app.focused, CommandLine)
        assert app.live.draft
        assert not app.live.paused
    kinds = [type(m) for m in posted]
    assert kinds == [
        MapView.AddVertex,
        MapView.TogglePause,
        MapView.RunLine,
        MapView.TogglePause,
        MapView.ToCommandLine,
    ]
    texts = frames(app)["harps/command"]["text"].tolist()
    assert texts[1:] == ["toggle", "heatmap", "toggle"]
    assert texts[0].startswith("v ")


async def test_quitting_during_a_step_carries_out_the_lines_typed_before_it(tmp_path: Path) -> None:
    app = console_app(tmp_path / "q.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        step = StepInProgress(app)
        command = app.query_one(CommandLine)
        for line in (POND, "target is not north of Pond"):
            command.value = line
            await pilot.press("enter")
        await pilot.press("ctrl+q", "y")  # the UI does not wait for the step
        assert app.is_running
        assert not app.live.recorder.closed
        step.release()
        for _ in range(100):
            await pilot.pause(0.05)
            if not app.is_running:
                break
        assert app.live.recorder.closed
        assert app.live.ended is not None
        assert app.live.ended.reason == "stopped"
    f = frames(app)
    assert f["harps/command"]["text"].tolist() == [POND, "target is not north of Pond"]
    assert f["harps/command"]["accepted"].tolist() == [True, True]
    assert len(f["harps/statement"]) == 1


async def test_the_quit_keys_ask_during_a_mission_and_not_after_it(tmp_path: Path) -> None:
    app = console_app(tmp_path / "q.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        for key in ("ctrl+c", "ctrl+q"):
            await pilot.press(key)
            assert isinstance(app.screen, ConfirmQuitScreen)
            await pilot.press("n" if key == "ctrl+c" else "escape")
            assert not isinstance(app.screen, ConfirmQuitScreen)
            assert app.is_running
        command = app.query_one(CommandLine)
        assert command.has_focus
        assert command.value == ""
        assert not app.live.recorder.closed
        await pilot.press("ctrl+q", "y")
        for _ in range(100):
            await pilot.pause(0.05)
            if not app.is_running:
                break
        assert not app.is_running
        assert app.live.ended is not None
        assert app.live.ended.reason == "stopped"
    finished = console_app(tmp_path / "f.mcap", flight_time_s=5)
    async with finished.run_test(size=(160, 50)) as pilot:
        finished.step_seconds(10)
        assert finished.live.finished
        await pilot.pause()
        await pilot.press("ctrl+q")  # over: no question asked
        for _ in range(100):
            await pilot.pause(0.05)
            if not finished.is_running:
                break
        assert not finished.is_running


async def test_the_summary_shows_the_truth_and_the_operators_figures(tmp_path: Path) -> None:
    app = console_app(tmp_path / "s.mcap", flight_time_s=60)
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, POND)
        await type_line(pilot, "target is not north of Pond")
        answered = 0
        while not app.live.finished:
            assert app.live.view.target_path == ()  # the truth stays hidden during the mission
            app.step_seconds(1)
            if app.live.pending is not None and answered < 2:
                await type_line(pilot, "y")
                answered += 1
        await pilot.pause()
        assert isinstance(app.screen, ResultScreen)
        view = app.live.view
        f = view.figures
        assert len(view.target_path) >= 50
        assert f.statements == 1
        assert f.sketches == 1
        assert f.distance_m > 100
        assert f.questions == sum(n for _, n in f.outcomes)
        assert ("yes", answered) in f.outcomes
        text = " ".join(str(app.screen.query_one(Static).render()).split())
        # seed 1 with the operator above: the target is not caught in the 60 s of flight
        assert "Not captured: the flight time ran out (60 s)" in text
        assert "TARGET CAPTURED" not in text
        assert f"questions {f.questions} asked: {answered} yes" in text
        assert "statements 1, " in text
        assert f"answers {f.right_answers} of {answered} right" in text
    log = frames(app)
    answers = log["harps/answer"]
    right = ((answers["answer"] == "yes") & (answers["truth_probability"] > 0.5)).sum()
    assert right == f.right_answers


async def test_the_event_feed_pages_back_through_its_history(tmp_path: Path) -> None:
    app = console_app(tmp_path / "f.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        command = app.query_one(CommandLine)
        for k in range(12):  # refused lines: each one is a feed line
            command.value = ""
            await type_line(pilot, f"cam {20 + k}")
        feed = app.query_one("#feed")
        newest = str(feed.render())
        assert "cam 31" in newest.splitlines()[-1]  # the newest line is last
        await pilot.press("pageup")
        back = str(feed.render())
        assert back != newest
        assert app._feed_back > 0
        assert str(feed.border_title) == f"events: {app._feed_back} lines back (PgDn for newer)"
        app.live.execute("cam 99")  # a new line while scrolled back: the page shown stays put
        app.refresh_views()
        assert str(feed.render()) == back
        await pilot.press("pageup", "pageup", "pageup")  # no further than the oldest line
        oldest = str(feed.render())
        assert app.live.view.feed[0].text in oldest
        await pilot.press("pagedown", "pagedown", "pagedown", "pagedown", "pagedown", "pagedown")
        assert "cam 99" in str(feed.render()).splitlines()[-1]
        assert app._feed_back == 0
        assert str(feed.border_title) == "events"


async def test_esc_and_a_map_key_together_reach_the_map_not_the_line(tmp_path: Path) -> None:
    """Over SSH Esc and the next key often come in one read, which parses as alt+key."""
    app = console_app(tmp_path / "a.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        command = app.query_one(CommandLine)
        assert command.has_focus
        await pilot.press("alt+2")
        await pilot.pause()
        assert app.live.camera == 2
        assert command.value == ""
        assert app.query_one(MapView).has_focus
        await pilot.press("colon")  # back to the line; an Alt+letter that is no map key types as ever
        await pilot.press("alt+x")
        await pilot.pause()
        assert app.live.camera == 2
    cmds = frames(app)["harps/command"]
    assert cmds["text"].tolist() == ["cam 2"]


async def test_the_legend_explains_every_glyph_and_the_map_names_destinations(tmp_path: Path) -> None:
    app = console_app(tmp_path / "l.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        await type_line(pilot, "legend")
        assert isinstance(app.screen, LegendScreen)
        text = " ".join(str(w.render()) for w in app.screen.query(Static))
        for phrase in (
            "the drone, pointing",
            "field of view",
            "Belief heatmap",
            "Pond",
            "Town",
            "the target's true path",
        ):
            assert phrase in text, phrase
        await pilot.press("escape")
        await pilot.press("escape")  # to the map: l opens it too
        await pilot.press("l")
        assert isinstance(app.screen, LegendScreen)
        await pilot.press("l")
        assert not isinstance(app.screen, LegendScreen)
        for _ in range(30):
            app.step_seconds(1)
            if app.live.view.decision is not None:
                break
        await pilot.pause()
        telemetry = str(app.query_one("#telemetry").render())
        node = app.live.view.decision.destination
        assert f"action: fly to node {node}" in telemetry
        assert "in the " in telemetry or "near the " in telemetry or "valley's" in telemetry


async def test_a_click_on_the_map_moves_the_cursor_and_adds_vertices_while_drawing(tmp_path: Path) -> None:
    app = console_app(tmp_path / "m.mcap")
    async with app.run_test(size=(160, 50)) as pilot:
        view = app.query_one(MapView)
        await pilot.click(MapView, offset=(21, 11))  # (1, 1) is the border's corner: content starts at (1, 1)
        await pilot.pause()
        assert isinstance(app.focused, CommandLine)  # a click points; the keyboard stays
        assert view.cursor == (20, 10)
        assert not app.live.draft
        await pilot.press("escape", "space")  # on the map, the first vertex at the cursor starts a sketch
        for offset in ((31, 11), (31, 19), (21, 19)):
            await pilot.click(MapView, offset=offset)
            await pilot.pause()
        assert len(app.live.draft) == 4
        proj = app.painter.projection(view.canvas_size.width, view.canvas_size.height)
        x, y = proj.point(30, 18)
        assert app.live.draft[2] == (round(x), round(y))
