"""Trial metrics against numbers worked out by hand from the hand-made trial (tests/analysis/logs.py)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harps.analysis.accuracy import Observation, compass_holds, softmax_term
from harps.analysis.metrics import COLUMNS, metrics_table, summary, trial_metrics
from harps.analysis.report import render_table
from harps.analysis.session_log import load_session
from harps.core.mission.events import AnswerGiven, QuestionAsked, TrialEnded, Truth
from tests.support.session_logs import METADATA, long_events, trial_events, write_events, write_trial


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    return load_session(write_trial(tmp_path_factory.mktemp("m") / "trial.mcap"))


def test_counts_capture_and_rates(frames) -> None:
    m = trial_metrics(frames)
    assert (m["session"], m["seed"], m["mode"], m["human"], m["planner"]) == ("trial", 7, "both", "sim", "predictive")
    assert m["captured"]
    assert m["time_to_capture_s"] == 42.0
    assert m["duration_s"] == 42.0
    assert m["reason"] == "capture"
    assert (m["decisions"], m["questions"], m["answers"], m["no_answer"], m["statements"], m["sketches"]) == (
        2,
        4,
        3,
        1,
        4,
        2,
    )
    assert m["availability"] == 3 / 4  # four questions, one answered Null
    assert m["sketch_rate_per_min"] == pytest.approx(2 / (42 / 60), rel=1e-12)
    assert math.isnan(m["view_rate_per_min"])  # the log has no camera topic
    assert m["consistent"] is True
    assert m["mismatch"] == ""
    assert not m["cut"]


def test_questions_cut_off_are_left_out_of_the_availability(tmp_path: Path) -> None:
    """A question its sketch's removal or the capture closed says nothing of whether the operator
    would have answered: it is counted apart and not in the availability's denominator."""
    events = trial_events(TrialEnded(42.0, "capture", True, 42.0, 2, 6, 3, 4, 2))
    end = events.pop()
    near = "Is the target near Pond?"
    events += [
        QuestionAsked(36.0, 2, near, 1, 51.0),
        AnswerGiven(37.0, 2, near, "closed_by_removal", 1.0, "near", "Pond", 0.5, [0.5] * 6, 140.0, 50.0),
        QuestionAsked(40.0, 0, "Is the target on a road?", 1, 55.0),
        AnswerGiven(42.0, 0, "Is the target on a road?", "closed_by_capture", 2.0, "road", "", 1.0, [], 140.0, 50.0),
        end,
    ]
    m = trial_metrics(load_session(write_events(tmp_path / "cut.mcap", events)))
    assert (m["questions"], m["answers"], m["no_answer"]) == (6, 3, 1)
    assert (m["closed_by_capture"], m["closed_by_removal"], m["closed_by_stop"], m["closed_by_timeout"]) == (1, 1, 0, 0)
    assert m["availability"] == 3 / 4  # as without them: three of the four the operator had time for
    assert m["consistent"] is True
    assert m["observations"] == 7  # fused as Null: no observation


def test_softmax_accuracy_by_hand(frames) -> None:
    # p_o / p_max per observation (Null is none):
    #   yes North of Pond      0.6 / max(lp) 0.6                   = 1.0
    #   no Inside Pond         (1 - 0.2) / max(1 - p) = 0.8 / 1.0   = 0.8
    #   yes on a road          truth 0.0 / 1                        = 0.0
    #   probably near Pond     0.5 / 0.8                            = 0.625
    #   not East of Barn       (1 - 0.7) / max(1 - p) = 0.3 / 1.0   = 0.3
    #   on a road (statement)  1.0 / 1                              = 1.0
    #   West of Ghost          0.4 / 0.8                            = 0.5
    m = trial_metrics(frames)
    assert m["observations"] == 7
    assert m["softmax_accuracy"] == pytest.approx((1.0 + 0.8 + 0.0 + 0.625 + 0.3 + 1.0 + 0.5) / 7, abs=1e-12)


def test_compass_accuracy_by_hand(frames) -> None:
    # target / sketch:                                     holds?
    #   yes North of Pond: (50, 150) above centroid y 50     yes
    #   no Inside Pond: (150, 50) outside the square         yes (the No is right)
    #   yes on a road: truth 0                                no
    #   near Pond: (140, 50) is 40 m out, <= 0.5 * 100 m      yes
    #   not East of Barn: x 140 < centroid x 250              yes
    #   on a road (statement): truth 1                        yes
    #   West of Ghost: no sketch called Ghost                 not judged
    assert trial_metrics(frames)["compass_accuracy"] == pytest.approx(5 / 6, abs=1e-12)


def _obs(
    relation: str, positive: bool, tp: float, lp: tuple[float, ...], x: float = 0.0, y: float = 0.0
) -> Observation:
    return Observation(0.0, relation, "Pond", positive, tp, lp, x, y)


def test_softmax_terms_and_their_edge_cases() -> None:
    assert softmax_term(_obs("north", True, 0.3, (0.1, 0.2, 0.3, 0.6))) == pytest.approx(0.5)
    assert softmax_term(_obs("north", False, 0.3, (0.1, 0.2, 0.3, 0.6))) == pytest.approx(0.7 / 0.9)
    assert softmax_term(_obs("road", False, 0.0, ())) == 1.0
    assert softmax_term(_obs("north", True, 0.0, (0.0,) * 6)) is None  # nothing could be said truly: not counted


def test_compass_heuristic_edges(frames) -> None:
    square = np.array([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)])
    assert compass_holds(_obs("inside", True, 0.5, (), 100.0, 50.0), square)  # the boundary counts as inside
    assert compass_holds(_obs("near", True, 0.5, (), 150.0, 50.0), square)  # exactly 0.5 sizes out
    assert not compass_holds(_obs("near", True, 0.5, (), 150.1, 50.0), square)
    assert compass_holds(_obs("south", False, 0.5, (), 50.0, 50.0), square)  # at the centroid: not south
    assert compass_holds(_obs("north", True, 0.5, (), 50.0, 60.0), None) is None


def test_a_trial_end_that_disagrees_with_the_events_is_flagged(tmp_path: Path) -> None:
    wrong = TrialEnded(42.0, "capture", True, 41.0, 2, 5, 3, 4, 2)  # one question too many, capture 1 s early
    m = trial_metrics(load_session(write_trial(tmp_path / "wrong.mcap", end=wrong)))
    assert m["consistent"] is False
    assert m["mismatch"] == "questions,time_to_capture_s"
    assert m["questions"] == 4
    assert m["time_to_capture_s"] == 42.0


def test_a_timeout_lasts_the_flight_time_from_the_config(tmp_path: Path) -> None:
    meta = {**METADATA, "config": {"drone": {"flight_time_s": 25.0}}}
    # the log stops at 20 s: a timeout lasts the configured flight time, whatever was logged last
    m = trial_metrics(load_session(write_events(tmp_path / "timeout.mcap", long_events(20), meta)))
    assert not m["captured"]
    assert math.isnan(m["time_to_capture_s"])
    assert m["duration_s"] == 25.0
    assert math.isnan(m["availability"])
    assert math.isnan(m["softmax_accuracy"])
    assert math.isnan(m["compass_accuracy"])
    assert m["sketch_rate_per_min"] == 0.0
    assert m["consistent"] is True


def test_a_cut_trial_lasts_to_its_last_logged_second(tmp_path: Path) -> None:
    m = trial_metrics(load_session(write_events(tmp_path / "cut.mcap", long_events(30)[:-1])))
    assert m["cut"]
    assert m["duration_s"] == 30.0
    assert m["consistent"] is None
    assert m["mismatch"] is None
    assert m["reason"] is None


def test_view_rate_counts_camera_switches_per_minute(frames) -> None:
    with_camera = dict(frames)
    with_camera["harps/camera"] = pd.DataFrame({"camera": ["a", "b", "c"]}, index=pd.Index([5.0, 9.0, 30.0], name="t"))
    assert trial_metrics(with_camera)["view_rate_per_min"] == pytest.approx(3 / (42 / 60))
    with_camera["harps/camera"] = with_camera["harps/camera"].iloc[:0]
    assert trial_metrics(with_camera)["view_rate_per_min"] == 0.0  # a camera topic without switches


def test_the_table_and_its_summary(tmp_path: Path, frames) -> None:
    timeout = write_events(tmp_path / "timeout.mcap", long_events(25))
    table = metrics_table([frames, timeout])
    assert list(table.columns) == list(COLUMNS)
    assert len(table) == 2
    assert list(table["session"]) == ["trial", "timeout"]
    assert table["decisions"].dtype == "Int64"
    assert table["captured"].dtype == "boolean"
    stats = summary(table)
    assert stats == {
        "n": 2,
        "captured": 1,
        "capture_rate": 0.5,
        "mean_time_to_capture_s": 42.0,
        "median_time_to_capture_s": 42.0,
        "sighted": 1,  # the capture at 42 s is the trial's first sighting; the timeout never saw its target
        "lost_after_sighting": 0,
        "median_first_sighting_s": 42.0,
        "cut": 0,
        "errors": 0,
    }
    empty = summary(table.iloc[:0])
    assert empty["n"] == 0
    assert math.isnan(empty["capture_rate"])
    assert math.isnan(empty["mean_time_to_capture_s"])


def test_a_target_seen_and_lost_counts_as_a_failed_interception(tmp_path: Path) -> None:
    events = [
        dataclasses.replace(e, zone=1) if isinstance(e, Truth) and e.t in (12.0, 13.0, 20.0) else e
        for e in long_events(25)
    ]
    seen = trial_metrics(load_session(write_events(tmp_path / "seen.mcap", events)))
    assert seen["first_sighting_s"] == 12.0
    assert not seen["captured"]
    never = write_events(tmp_path / "never.mcap", long_events(25))
    assert math.isnan(trial_metrics(load_session(never))["first_sighting_s"])
    table = metrics_table([tmp_path / "seen.mcap", never])
    stats = summary(table)
    assert (stats["sighted"], stats["lost_after_sighting"], stats["median_first_sighting_s"]) == (1, 1, 12.0)
    caption = str(render_table(table.assign(error=None), {**stats, "refused": 0}).caption)
    assert caption.splitlines()[1] == "the target was seen in 1 (first at a median 12 s), and lost after it in 1"


def test_belief_error_is_the_distance_from_the_belief_mean_to_the_interpolated_truth(tmp_path: Path) -> None:
    """In the test trial the belief's mean stays at (100, 80) while the target drives north from
    (140, 50) at 1 m/s: at t = 1 the error is hypot(40, 29)."""
    from harps.analysis.metrics import belief_error

    frames = load_session(write_trial(tmp_path / "t.mcap"))
    error = belief_error(frames)
    assert len(error) == len(frames["harps/belief"])
    assert error.name == "belief_error_m"
    assert error.loc[1.0] == pytest.approx(math.hypot(40.0, 29.0))
    truth = frames["harps/truth"]
    halfway = pd.DataFrame({"mean_x": [100.0], "mean_y": [80.0]}, index=pd.Index([1.5], name="t"))
    between = belief_error({"harps/belief": halfway, "harps/truth": truth})
    assert between.iloc[0] == pytest.approx(math.hypot(40.0, 80.0 - 51.5))  # truth interpolated
