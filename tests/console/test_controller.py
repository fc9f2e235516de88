"""ConsoleSession: operator lines reach the session and the log, mistakes are refused and logged."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from harps.analysis.session_log import load_session
from harps.console.controller import ConsoleSession
from harps.core.mission.modes import Mode
from harps.core.mission.session import SessionConfig
from harps.core.mission.survey import (
    MDMT_ITEMS,
    RTLX_ITEMS,
    SURVEY_ITEMS,
    RatingError,
    parse_rating,
    scores,
)
from harps.core.mission.trial import TrialSpec, default_console_log
from harps.core.planning.decision_maker import LIVE_PLANNER
from harps.replay.playback import Recording


def console(tmp_path: Path, mode: Mode = "both", seed: int = 3, particles: int = 2000) -> ConsoleSession:
    spec = TrialSpec(seed=seed, session=SessionConfig(mode=mode, human="operator").with_budget(300, particles))
    return ConsoleSession(spec.load(), spec, tmp_path / "c.mcap", start_ns=0)


def test_sketches_by_line_and_by_vertices_statements_and_cameras_are_logged(tmp_path: Path) -> None:
    live = console(tmp_path)
    assert live.execute("sketch Pond 215,330 300,300 330,230 240,190").ok
    for line in ("v 110 610", "v 270 640", "v 999 999", "undo", "v 300 560", "v 120 470"):
        assert live.execute(line).ok
    assert live.draft == ((110.0, 610.0), (270.0, 640.0), (300.0, 560.0), (120.0, 470.0))
    reply = live.execute("done Woods slow")
    assert reply.ok
    assert "walking speed x0.5" in reply.message
    assert not live.draft
    assert live.labels == ("Pond", "Woods")
    assert live.execute("target is not north of pond").ok
    bad = live.execute("target is nrth of pond")
    assert not bad.ok
    assert "did you mean: north" in bad.message
    assert live.execute("cam 3").ok
    assert live.camera == 3
    assert live.camera_name() == "Farm"
    live.run_for(5)
    live.close()
    frames = load_session(tmp_path / "c.mcap")
    commands = frames["harps/command"]
    assert commands["text"].tolist()[:3] == ["sketch Pond 215,330 300,300 330,230 240,190", "v 110 610", "v 270 640"]
    assert commands["accepted"].tolist().count(False) == 1
    assert commands[~commands["accepted"]]["reply"].iloc[0] == bad.message
    sketches = frames["harps/sketch"]
    assert sketches["label"].tolist() == ["Pond", "Woods"]
    assert sketches["source"].tolist() == ["operator"] * 2
    assert sketches["speed_factor"].tolist()[1] == 0.5
    statement = frames["harps/statement"].iloc[0]
    assert statement["text"] == "Target is not North of Pond"
    assert statement["source"] == "operator"
    assert frames["harps/camera"]["name"].tolist() == ["Farm"]
    assert frames["harps/trial/end"]["reason"].tolist() == ["stopped"]
    assert not frames["session"]["cut"].iloc[0]


def test_drafting_mistakes_and_the_mode_are_explained(tmp_path: Path) -> None:
    live = console(tmp_path, mode="active")
    assert "add at least 3" in live.execute("done Pond").message
    assert "no vertex to undo" in live.execute("undo").message
    assert "no sketch is being drawn" in live.execute("cancel").message
    assert "off the map" in live.execute("v -5 20").message
    assert "statements are not part of 'active' mode" in live.execute("target is on the road").message
    assert "no question is waiting" in live.execute("y").message
    assert "encloses" in live.execute("sketch Dot 1,1 2,1 1,2").message  # too small: refused by the codebook
    assert live.execute("v 1 1").ok
    cancelled = live.execute("cancel")
    assert cancelled.ok
    assert cancelled.message == "sketch cancelled (1 vertex dropped)"
    assert live.draft == ()
    robot = console(tmp_path / "r", mode="robot")
    assert "sketches are not part of 'robot' mode" in robot.execute("sketch Pond 215,330 300,300 330,230").message
    assert "sketches are not part of 'robot' mode" in robot.execute("sketch Dot 1,1 2,1 1,2").message  # mode first
    assert "sketches are not part of 'robot' mode" in robot.execute("v 10 10").message  # at the first vertex
    live.close()
    robot.close()


def test_questions_are_answered_or_time_out_as_null(tmp_path: Path) -> None:
    live = console(tmp_path, seed=1)
    assert live.execute("sketch Pond 215,330 300,300 330,230 240,190").ok
    answered = timed_out = 0
    for _ in range(200):
        live.advance()
        view = live.view
        if view.pending is not None and answered < 2:
            assert view.pending[1].startswith("Is the target")
            assert view.question_expires is not None
            assert view.question_expires >= view.t
            assert live.execute("n").ok
            answered += 1
        if live.finished:
            break
    live.close()
    answers = load_session(tmp_path / "c.mcap")["harps/answer"]
    assert answers["answer"].tolist()[:2] == ["no", "no"]
    timed_out = int((answers["answer"] == "no_answer").sum())
    assert len(answers) >= 3
    assert timed_out == len(answers) - 2


def test_pause_and_speed_are_console_state(tmp_path: Path) -> None:
    live = console(tmp_path)
    assert live.execute("pause").ok
    assert live.paused
    assert live.execute("speed 8").message == "paused at 8x"
    assert live.execute("resume").ok
    assert not live.paused
    assert live.speed == 8.0
    assert live.execute("heatmap").message == "belief heatmap hidden"
    live.close()


def test_survey_items_ratings_and_scores(tmp_path: Path) -> None:
    assert len(RTLX_ITEMS) == 6
    assert len(MDMT_ITEMS) == 8
    assert {i.scale for i in MDMT_ITEMS} == {"reliable", "capable"}
    assert parse_rating("na", MDMT_ITEMS[0]) is None
    assert parse_rating("6", RTLX_ITEMS[0]) == 6.0
    with pytest.raises(
        RatingError, match=r"^Mental demand: .* whole number from 0 \(very low\) to 7 \(very high\); got 'na'"
    ):
        parse_rating("na", RTLX_ITEMS[0])
    with pytest.raises(RatingError, match=r"to 7 \(very\), or na if it does not apply; got '9'"):
        parse_rating("9", MDMT_ITEMS[0])
    for bad in ("3.5", "-1", "1e0", "７"):  # ratings are whole points of the scale; a fullwidth 7 is no ASCII digit
        with pytest.raises(RatingError, match="whole number"):
            parse_rating(bad, RTLX_ITEMS[1])
    values: list[float | None] = [3, 1, 4, 2, 3, 2, 5, 5, 6, None, 5, 5, 4, None]
    answers = list(zip(SURVEY_ITEMS, values, strict=True))
    assert scores(answers) == pytest.approx(
        {"rtlx": 2.5, "mdmt_reliable": 16 / 3, "mdmt_capable": 14 / 3, "mdmt_trust": 30 / 6}
    )
    live = console(tmp_path)
    live.answer_survey(answers)
    live.close()
    survey = load_session(tmp_path / "c.mcap")["harps/survey"]
    assert survey["instrument"].tolist() == ["rtlx"] * 6 + ["mdmt"] * 8
    assert survey["value"].isna().sum() == 2
    assert survey["value"].iloc[0] == 3.0


def test_console_log_name_is_start_time_and_seed() -> None:
    assert default_console_log("logs", 7, 1_700_000_000_000_000_000) == Path("logs/session-20231114T221320Z-seed7.mcap")


def test_nothing_reaches_the_robot_after_the_trial(tmp_path: Path) -> None:
    live = console(tmp_path)
    live.close()
    for line in ("target is on the road", "sketch Pond 215,330 300,300 330,230", "v 1 1", "y"):
        reply = live.execute(line)
        assert not reply.ok
        assert "the trial is over" in reply.message
    assert live.execute("cam 2").ok  # looking is still allowed
    assert live.session.summary()["statements"] == 0


def test_the_screen_never_sees_the_clock_run_ahead_while_a_worker_steps(tmp_path: Path) -> None:
    live = console(tmp_path)
    stop = threading.Event()

    def worker() -> None:
        while not stop.is_set() and not live.finished and live.t < 150:
            live.advance()

    thread = threading.Thread(target=worker)
    thread.start()
    seen = [live.t]
    while thread.is_alive():
        view = live.view  # one snapshot: its clock and its action's end belong together
        seen.append(view.t)
        if view.pending is not None and view.action_end is not None:
            assert view.action_end >= view.t
    stop.set()
    thread.join()
    live.close()
    assert all(b >= a for a, b in zip(seen, seen[1:], strict=False)), "the published time went backwards"
    assert seen[-1] > 20


def test_the_log_says_how_the_console_planned(tmp_path: Path) -> None:
    """Anytime planning (the live console) is recorded with its floor and cap; a scripted console
    plans with the simulation budget and says so."""
    spec = TrialSpec(seed=3, session=SessionConfig(human="operator").with_budget(300, 2000))
    for anytime, expected in (
        (True, {"budget": "wall clock", "floor": 300, "cap": 5000, "margin_s": 0.5}),
        (False, {"budget": "simulations", "simulations": 300}),
    ):
        path = tmp_path / f"{anytime}.mcap"
        ConsoleSession(spec.load(), spec, path, start_ns=0, anytime=anytime, sims_cap=5000).close()
        assert load_session(path)["session"]["config"].iloc[0]["planning"] == expected


def test_a_mode_refuses_by_name_before_anything_else_is_checked(tmp_path: Path) -> None:
    live = console(tmp_path, mode="robot")
    refusals = {
        "v 10 10": "sketches are not part of 'robot' mode",
        "sketch A 10,10 50,10 50,50": "sketches are not part of 'robot' mode",
        "target is north of Nowhere": "statements are not part of 'robot' mode",
        "y": "questions are not part of 'robot' mode",
    }
    for line, message in refusals.items():
        reply = live.execute(line)
        assert not reply.ok, (line, reply.message)
        assert message in reply.message, (line, reply.message)
    passive = console(tmp_path / "p", mode="passive")
    assert "questions are not part of 'passive' mode" in passive.execute("d").message
    live.close()
    passive.close()


def test_the_clock_commands_are_refused_once_the_trial_is_over(tmp_path: Path) -> None:
    live = console(tmp_path)
    live.run_for(2000)
    assert live.finished
    for line in ("resume", "pause", "speed 4"):
        reply = live.execute(line)
        assert not reply.ok
        assert "the trial is over: the clock has stopped" in reply.message
    live.close()


def test_the_console_says_what_became_of_a_sketch_and_warns_of_a_contradiction(tmp_path: Path) -> None:
    live = console(tmp_path)
    assert live.execute("sketch Box 100,100 300,100 300,300 100,300").message == "sketch 'Box' added (4 vertices)"
    assert (
        "your outline crossed itself: drawn as its convex hull"
        in live.execute("sketch Bow 500,500 700,700 700,500 500,700").message
    )
    dented = live.execute("sketch Dent 100,500 300,500 200,550 300,700 100,700").message
    assert "drawn as its convex hull: 1 of your 5 points were inside it or repeated" in dented
    octagon = "sketch Oct 100,800 150,780 200,800 220,850 200,900 150,920 100,900 80,850"
    assert "reduced from 8 to 4 vertices" in live.execute(octagon).message
    # a 100 m square holds about 1% of the prior belief: saying the target is in it contradicts the belief
    assert live.execute("sketch Small 850,850 950,850 950,950 850,950").ok
    contradiction = live.execute("target is inside Small")
    assert contradiction.ok
    assert "(the robot thought this had probability 0.0" in contradiction.message
    assert contradiction.message.endswith("; sent anyway)")
    replies = [live.execute("target is inside Small").message for _ in range(3)]
    assert "sent anyway" not in replies[-1]  # by now the belief agrees
    live.close()
    believed = load_session(tmp_path / "c.mcap")["harps/statement"]["belief_probability"].tolist()
    assert believed[0] < 0.05
    assert believed[0] < believed[1] < believed[2]


def test_a_removed_sketch_is_never_asked_about_again(tmp_path: Path) -> None:
    live = console(tmp_path)
    assert live.execute("sketch Pond 215,330 300,300 330,230 240,190").ok
    assert live.execute("sketch Farm 500,100 700,100 700,300 500,300").ok
    reply = live.execute("remove pond")
    assert reply.ok
    assert reply.message == "the robot no longer asks about 'Pond' (your statements about it still count)"
    again = live.execute("remove Pond")
    assert not again.ok
    assert "already asks nothing about 'Pond'" in again.message
    assert "no sketch called 'Lake'" in live.execute("remove Lake").message
    assert live.execute("target is not north of Pond").ok  # still a landmark to speak of
    pond = set(live.session.codebook.relation_question_ids("Pond"))
    offered: set[int] = set()
    for _ in range(60):
        live.advance()
        offered |= set(live.session.model.offered)
        if live.pending is not None:
            assert live.pending[0] not in pond
            live.execute("d")
        if live.finished:
            break
    assert offered
    assert not offered & pond
    live.close()
    log = load_session(tmp_path / "c.mcap")
    assert log["harps/sketch/retired"]["label"].tolist() == ["Pond"]
    asked = set(log["harps/question"]["question_id"])
    assert not asked & pond
    robot = console(tmp_path / "r", mode="robot")
    assert "sketches are not part of 'robot' mode" in robot.execute("remove Pond").message
    robot.close()


def test_what_a_camera_shows_and_a_point_can_be_stated(tmp_path: Path) -> None:
    """A camera's view and a point's disc become reference regions the first time a statement
    names them, and are fused like any sketch; replay shows them with their accuracy."""
    live = console(tmp_path)
    cam = live.scenario.cameras[1]
    seen = live.execute("target is seen by cam 2")
    assert seen.ok
    assert seen.message.startswith("told the robot: Target is seen by cam 2")
    assert live.execute("target is not near 500, 500").message == "told the robot: Target is not near 500,500"
    assert live.execute("target is probably in view of camera 2").ok  # the region exists now: no second sketch
    for line, message in (
        ("target is seen by cam 9", "there is no camera 9"),
        ("target is near 5000,10", "outside the map"),
        ("target is seen by Pond", "say which camera"),
    ):
        reply = live.execute(line)
        assert not reply.ok, (line, reply.message)
        assert message in reply.message, (line, reply.message)
    assert live.labels == ("cam 2", "500,500")
    region = live.session.codebook.find("cam 2")
    assert region is not None
    assert region.relations is not None
    x, y = cam.position
    heading = np.radians(cam.heading_deg)
    inside = (x + 0.6 * cam.range_m * np.sin(heading), y + 0.6 * cam.range_m * np.cos(heading))
    assert Polygon(region.vertices).contains(Point(*inside))  # the view's middle lies in the region
    live.close()
    log = load_session(tmp_path / "c.mcap")
    sketches = log["harps/sketch"]
    assert sketches["label"].tolist() == ["cam 2", "500,500"]
    assert sketches["source"].tolist() == ["camera", "point"]
    statements = log["harps/statement"]
    assert statements["text"].tolist() == [
        "Target is seen by cam 2",
        "Target is not near 500,500",
        "Target is probably seen by cam 2",
    ]
    assert statements["relation"].tolist() == ["inside"] * 3
    assert statements["truth_probability"].between(0, 1).all()
    recording = Recording(tmp_path / "c.mcap")
    history = [h for h in recording.history if h.kind == "statement"]
    assert len(history) == 3
    assert all(h.accuracy is not None for h in history)


def test_a_failed_planner_warm_up_is_told_in_the_feed(tmp_path: Path) -> None:
    import sys

    from harps.core.mission.warmup import PlannerWarmup

    live = console(tmp_path)
    live.warmup = PlannerWarmup([sys.executable, "-c", "raise SystemExit(3)"])
    live.session.planning.standby = live.warmup.busy
    for _ in range(3):
        live.advance()
    lines = [f.text for f in live.view.feed]
    assert sum("warm-up process failed (exit 3)" in line for line in lines) == 1
    assert live.view.decision is not None
    assert live.view.decision.source != "heuristic"
    live.close()


def test_a_statement_at_the_console_keeps_the_robot_from_asking_about_it(tmp_path: Path) -> None:
    """``you said: Target is seen by cam 2`` is not followed by a question about cam 2 for the
    scenario's ``questions.recent_statement_s`` (the live console's planner plans ahead)."""
    spec = TrialSpec(seed=3, session=SessionConfig(human="operator", planner=LIVE_PLANNER).with_budget(300, 2000))
    live = ConsoleSession(spec.load(), spec, tmp_path / "c.mcap", start_ns=0)
    for _ in range(3):
        live.advance()
    assert live.execute("target is seen by cam 2").ok
    told_t = live.view.t
    cam = set(live.session.codebook.relation_question_ids("cam 2"))
    assert live.session.withheld_questions == cam
    for _ in range(45):
        live.advance()
    live.close()
    frames = load_session(tmp_path / "c.mcap")
    window = spec.load().questions.recent_statement_s
    decisions = frames["harps/decision"]
    soon = decisions[(decisions.index >= told_t) & (decisions.index < told_t + window)]
    assert len(soon)
    assert all(not cam & {*offered, asked} for offered, asked in zip(soon["offered"], soon["question_id"], strict=True))
    assert cam & set(decisions[decisions.index >= told_t + window]["offered"].explode())  # then it may ask again


def test_the_live_answer_window_is_in_wall_clock_seconds(tmp_path: Path) -> None:
    """At 2x a question stays open twice the simulated time, the same time for the person; a
    scripted (manual-clock) console keeps simulated seconds, so a script is exact."""
    spec = TrialSpec(seed=1, session=SessionConfig(human="operator").with_budget(simulations=100, particles=500))
    scenario = spec.load()
    window = scenario.questions.answer_window_s
    live = ConsoleSession(scenario, spec, tmp_path / "live.mcap", start_ns=0, speed=2.0, anytime=True)
    try:
        assert live.session.desk.window_s == 2 * window
        live.execute("speed 4")
        assert live.session.desk.window_s == 4 * window
    finally:
        live.close()
        if live.warmup is not None:
            live.warmup.stop()
    scripted = ConsoleSession(scenario, spec, tmp_path / "script.mcap", start_ns=0, speed=2.0)
    try:
        assert scripted.session.desk.window_s == window
    finally:
        scripted.close()
