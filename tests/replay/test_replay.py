"""``harps replay``: the recording as a function of time, the replay console's keys, a cut file's
notice, and a snapshot; on logs from ``harps sim`` and from the console."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.console.widgets import CanvasView, Panel
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, run_trial
from harps.replay.app import ReplayApp, Timeline, create_replay
from harps.replay.playback import Recording
from tests.support.console_apps import QUICK, sample_logs


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("replay")
    sim, console = sample_logs(out)
    cut = out / "cut.mcap"
    data = sim.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    return {"sim": sim, "console": console, "cut": cut}


def test_the_recording_at_any_second(logs: dict[str, Path]) -> None:
    r = Recording(logs["sim"])
    assert not r.cut
    assert r.duration > 0
    assert [m.t for m in r.moments] == sorted(m.t for m in r.moments)
    assert r.moments[-1].kind in ("capture", "end")
    answers = r.frames["harps/answer"]
    for h in (h for h in r.history if h.kind == "answer"):
        row = answers.loc[h.t]
        row = row.iloc[0] if hasattr(row, "iloc") and row.ndim > 1 else row
        expected = {"yes": row.truth_probability, "no": 1 - row.truth_probability}.get(row.answer)
        assert h.accuracy == (pytest.approx(expected) if expected is not None else None)
    asked = r.frames["harps/question"].index[0]
    assert r.pending_question(asked) is not None  # asked, not yet answered
    answered = r.frames["harps/answer"].index[0]
    assert r.pending_question(answered) is None
    t = r.duration / 2
    assert r.drone(t) is not None
    assert len(r.trail(t)) <= len(r.trail(r.duration))
    assert all(s[1].shape[1] == 2 for s in r.sketches(r.duration))
    assert r.next_moment(0.0) == 0  # at the start, moments at t = 0 count
    last = r.previous_moment(r.duration)
    assert last is not None
    assert r.moments[last].t < r.duration


def test_every_moment_is_reached_in_order_even_several_in_one_second(logs: dict[str, Path]) -> None:
    r = Recording(logs["sim"])
    seen, index, t = [], None, 0.0
    while (index := r.next_moment(t, index)) is not None:
        seen.append(index)
        t = r.moments[index].t
    assert seen == list(range(len(r.moments)))
    back, index = [], len(r.moments) - 1  # on the last moment
    while (index := r.previous_moment(t, index)) is not None:
        back.append(index)
        t = r.moments[index].t
    assert back == list(range(len(r.moments) - 2, -1, -1))


def test_a_question_asked_again_in_the_second_it_timed_out_is_waiting(logs: dict[str, Path]) -> None:
    import pandas as pd

    frames = dict(Recording(logs["sim"]).frames)
    frames["harps/question"] = pd.DataFrame(
        {"question_id": [7, 7], "text": ["Q?", "Q?"], "decision": [0, 1]}, index=pd.Index([10.0, 20.0], name="t")
    )
    frames["harps/answer"] = pd.DataFrame(
        {"question_id": [7], "answer": ["null"], "text": ["Q?"], "truth_probability": [0.5]},
        index=pd.Index([20.0], name="t"),
    )  # the first asking timed out at 20
    r = Recording(logs["sim"], frames=frames)
    assert r.pending_question(15.0) == "Q?"
    assert r.pending_question(20.0) == "Q?"
    assert r.pending_question(5.0) is None


def test_a_log_whose_scenario_is_gone_says_so_and_takes_one_given(tmp_path: Path, capsys) -> None:

    toml = tmp_path / "mine.toml"
    toml.write_text((resources.files("harps.core.domain") / "scenarios" / "small.toml").read_text())
    log = tmp_path / "mine.mcap"
    run_trial(TrialSpec(seed=1, scenario=str(toml), session=SessionConfig().with_budget(**QUICK)), log)
    toml.unlink()
    r = Recording(log)
    assert "cannot be loaded" in r.scenario_problem
    assert r.scenario.name == "valley"
    from harps.core.domain.scenario import load_scenario

    given = Recording(log, scenario=load_scenario("small"))
    assert given.scenario_problem == ""
    assert given.scenario.name == "small"
    assert all(given.node(d) is not None for d in given.frames["harps/decision"]["destination"])
    assert r.node(10_000) is None


async def test_replay_keys_play_seek_jump_truth_and_cameras(logs: dict[str, Path]) -> None:
    app = create_replay(logs["console"], clock="manual")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        assert app.t == 0
        assert not app.playing
        await pilot.press("space")
        assert app.playing
        app.advance(10)
        assert app.t == pytest.approx(10)
        await pilot.press("space", "right")
        assert not app.playing
        assert app.t == pytest.approx(15)
        await pilot.press("shift+left")
        assert app.t == 0
        await pilot.press("n")
        assert app.t == pytest.approx(app.recording.moments[0].t)
        await pilot.press("end")
        assert app.t == pytest.approx(app.recording.duration)
        await pilot.press("p")
        assert app.t < app.recording.duration
        await pilot.press("plus", "plus")
        assert app.speed == 4.0
        await pilot.press("t")
        assert app.show_truth
        assert "target (truth)" in str(app.query_one("#map").border_subtitle)
        await pilot.press("3")
        assert "Farm" in str(app.query_one("#camera", CanvasView).border_title)
        await pilot.click(Timeline, offset=(1, 1))
        assert app.t < 1.0
        await pilot.press("end")
        shown = str(app.query_one("#history").text).splitlines()
        lines = app.recording.history_until(app.t)
        assert "operator: Target is not North of Pond" in lines[0].text
        assert shown[-1].endswith(lines[-1].text) or lines[-1].text[:30] in shown[-1]  # the newest, last


async def test_a_cut_file_plays_to_the_cut_with_a_notice(logs: dict[str, Path]) -> None:
    app = create_replay(logs["cut"], clock="manual")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        notice = str(app.query_one("#notice", Panel).text)
        assert "CUT FILE (recovered)" in notice
        full = Recording(logs["sim"])
        assert 0 < app.recording.duration < full.duration
        await pilot.press("space")
        app.advance(10_000)
        assert app.t == pytest.approx(app.recording.duration)
        assert not app.playing


def test_replay_snapshot(snap_compare) -> None:
    """A recorded log (tests.support.recorded_views): only a change of the replay repaints it."""
    from tests.support.recorded_views import REPLAY_LOG

    async def run_before(pilot) -> None:
        await pilot.pause()
        await pilot.press("n", "n", "n", "t")
        pilot.app.clear_notifications()  # toasts time out in wall time
        await pilot.pause()

    app = ReplayApp(Recording(REPLAY_LOG), clock="manual")
    assert snap_compare(app, terminal_size=(120, 40), run_before=run_before)


def test_cli_refuses_what_is_not_a_session(tmp_path: Path, capsys) -> None:
    assert main(["replay", str(tmp_path / "none.mcap")]) == EXIT_USAGE
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_text("not an mcap file")
    assert main(["replay", str(junk)]) == EXIT_USAGE
    assert "harps replay:" in capsys.readouterr().err


async def test_moments_sharing_a_timeline_cell_show_the_weightiest(logs: dict[str, Path]) -> None:
    """The console log has a sketch, a statement and a question in its first second: the cell
    shows the sketch, and a capture or the end outranks everything."""
    app = ReplayApp(Recording(logs["console"]), clock="manual")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        kinds_at_start = {m.kind for m in app.recording.moments if m.t < 1.0}
        assert {"sketch", "statement"} <= kinds_at_start
        line = str(app.query_one(Timeline).text)
        assert line[0] == "k"
        assert line.rstrip("─")[-1] in "|C"
        status = str(app.query_one("#status").render())
        assert "PAUSED 1x" in status  # at 80 columns the clock state comes before the file name
