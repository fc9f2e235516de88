"""The tuning benchmark's settings: what a result file's setting plays, and the flags it refuses."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from benchmarks import capture_runs
from harps.core.domain.scenario import load_scenario
from harps.core.planning.decision_maker import CloseSearch

SETTING = {"policy": "pomcp", "close_search": True, "default_move": "none", "set": {}}


def test_a_setting_plays_its_discount_and_close_search() -> None:
    default = load_scenario("default")
    assert capture_runs.scenario_of(SETTING) == default  # no discount given: the scenario's own
    changed = capture_runs.scenario_of({**SETTING, "discount": 0.995})
    assert changed.reward.discount_per_s == 0.995
    assert default.reward.discount_per_s == 0.99
    assert changed.roads == default.roads
    assert changed.reward.capture == default.reward.capture
    config = capture_runs.session_config({**SETTING, "close": {"tree_depth": 4, "spread_m": 300.0}})
    assert config.close_search == CloseSearch(spread_m=300.0, tree_depth=4)
    assert capture_runs.session_config({**SETTING, "close_search": False}).close_search is None
    assert capture_runs.session_config(SETTING).rollout == "greedy"  # a setting saved before the flag
    assert capture_runs.session_config({**SETTING, "rollout": "random"}).rollout == "random"
    assert capture_runs.session_config(SETTING).tie_break == "none"  # a setting saved before the flag
    assert capture_runs.session_config({**SETTING, "tie_break": "sighting"}).tie_break == "sighting"
    assert capture_runs.session_config(SETTING).particles == 10_000  # a setting saved before the flag
    assert capture_runs.session_config({**SETTING, "particles": 30_000}).particles == 30_000


def test_progress_is_told_every_twentieth_of_the_run(capsys: pytest.CaptureFixture[str]) -> None:
    trials = [{"captured": i % 2 == 0, "first_sighting_s": None} for i in range(1, 41)]
    for done in range(1, 41):
        capture_runs.report_progress(trials[:done], 40, float(done))
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 20  # every 2nd trial of 40
    assert lines[0] == "2 of 40 trials, 1 captured (2 s)"
    assert lines[-1] == "40 of 40 trials, 20 captured (40 s)"
    capture_runs.report_progress(trials[:7], 7, 3.0)  # fewer than 20 trials: every one
    assert capsys.readouterr().err == "7 of 7 trials, 3 captured (3 s)\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--no-close-search", "--close-depth", "4"], "leave them out with --no-close-search"),
        (["--close-depth", "0"], "argument --close-depth: expected a whole number of at least 1, got 0"),
        (["--discount", "1.5"], "--discount must lie in (0, 1]"),
        (["--set", "nonsense=1"], "no PlannerConfig field 'nonsense'"),
        (["--default-move", "heuristic"], "set tie_break='none' with a default_move"),
        (["--particles", "0"], "argument --particles: expected a whole number of particles from 1 to 1,000,000, got 0"),
        (["--set", "simulations=2.5"], "--set: 'simulations=2.5': simulations takes int or None"),
        (["--workers", "0"], "argument --workers: expected a whole number of at least 1, got 0"),
        (["--seeds", "5-1"], "argument --seeds: expected first-last with 0 <= first <= last"),
        (["--out", "/nonexistent/x.json"], "the folder of '/nonexistent/x.json' does not exist"),
    ],
)
def test_bad_flags_stop_before_any_trial(
    argv: list[str], message: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["capture_runs.py", "--seeds", "1-2", *argv])
    with pytest.raises(SystemExit) as stop:
        capture_runs.main()
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def _trials(path: Path, trials: object) -> str:
    path.write_text(json.dumps({"setting": {}, "trials": trials}))
    return str(path)


def test_compare_pairs_the_common_seeds(tmp_path: Path) -> None:
    a = capture_runs.results_file(
        _trials(
            tmp_path / "a.json",
            [
                {"seed": 1, "captured": True, "first_sighting_s": 3.0},
                {"seed": 2, "captured": True, "first_sighting_s": 1.0},
                {"seed": 3, "captured": False, "first_sighting_s": None},
            ],
        )
    )
    b = capture_runs.results_file(
        _trials(
            tmp_path / "b.json",
            [
                {"seed": 2, "captured": False, "first_sighting_s": None},
                {"seed": 3, "captured": True, "first_sighting_s": 9.0},
                {"seed": 4, "captured": True, "first_sighting_s": 2.0},
            ],
        )
    )
    line = capture_runs.compare(a, b)
    assert line.startswith("2 common seeds:")
    assert "only the first 1, only the second 1, McNemar p = 1" in line
    c = capture_runs.results_file(_trials(tmp_path / "c.json", [{"seed": 9, "captured": True}]))
    with pytest.raises(ValueError, match="share no seed"):
        capture_runs.compare(a, c)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "is not JSON"),
        ("[1, 2]", "has no list of trials"),
        ('{"setting": {}}', "has no list of trials"),
        ('{"trials": [{"seed": 1}]}', "trial 0 lacks"),
        ('{"trials": [{"seed": "1", "captured": true}]}', "trial 0 lacks"),
    ],
)
def test_a_broken_results_file_is_told_in_one_line(
    content: str, message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    monkeypatch.setattr(sys, "argv", ["capture_runs.py", "--compare", str(bad), str(bad)])
    with pytest.raises(SystemExit) as stop:
        capture_runs.main()
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert message in err
    assert len(err.splitlines()) == 2
