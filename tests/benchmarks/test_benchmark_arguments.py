"""Every benchmark script refuses a bad argument in one line with exit code 2, before any work."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import pytest

CASES = [
    ("answer_window", ["--trials", "0"], "argument --trials: expected a whole number of at least 1, got 0"),
    ("answer_window", ["--first-seed", "-1"], "argument --first-seed: expected a whole number of at least 0"),
    ("belief_calibration", ["--seeds", "abc"], "argument --seeds: expected seeds as first-last"),
    ("belief_calibration", ["--spread-m", "-5"], "argument --spread-m: expected a positive number"),
    ("console", ["--speed", "0"], "argument --speed: expected a clock speed above 0"),
    ("console", ["--keys", "0"], "argument --keys: expected a whole number of at least 1"),
    ("deadline_overshoot", ["--searches", "0"], "argument --searches: expected a whole number of at least 1"),
    ("decision_agreement", ["--seeds", "0"], "argument --seeds: expected a whole number of at least 1"),
    ("decision_agreement", ["--set", "default_z="], "--set: 'default_z=': give FIELD=VALUE"),
    ("filter_step", ["--particles", "0"], "argument --particles: expected a whole number of particles"),
    ("filter_step", ["--repeats", "0"], "argument --repeats: expected a whole number of at least 1"),
    ("first_start", ["--runs", "0"], "argument --runs: expected a whole number of at least 1"),
    ("predictive_agreement", ["--sims", "0"], "argument --sims: expected a whole number of simulations"),
    ("regime_oracle", ["--seeds", "5-1"], "argument --seeds: expected first-last with 0 <= first <= last"),
    ("regime_oracle", ["--workers", "-1"], "argument --workers: expected a whole number of at least 1"),
    ("regime_oracle", ["--out", "/nonexistent/x.json"], "the folder of '/nonexistent/x.json' does not exist"),
    ("river_sides", ["/nonexistent.json"], "cannot read '/nonexistent.json'"),
    ("seed_blocks", ["/nonexistent"], "no trials.csv in /nonexistent"),
    ("seed_blocks", [".", "--block", "0"], "argument --block: expected a whole number of at least 1"),
    ("session_log_load", ["--decision-every", "0"], "argument --decision-every: expected a whole number"),
    ("subset_power", ["--only-a", "1", "--only-b", "1", "--seeds", "10", "--seed", "-1"], "argument --seed:"),
    ("subset_power", ["--only-a", "1", "--only-b", "1", "--seeds", "10", "--alpha", "1"], "argument --alpha:"),
    ("value_gaps", ["--budgets", "0"], "argument --budgets: expected a whole number of simulations from 100"),
    ("value_gaps", ["--tie-z", "-1"], "argument --tie-z: expected a number of standard errors, at least 0"),
    ("value_gaps", ["--out", "/nonexistent/x.json"], "the folder of '/nonexistent/x.json' does not exist"),
]


@pytest.mark.parametrize(("script", "argv", "message"), CASES, ids=[f"{c[0]} {' '.join(c[1])}" for c in CASES])
def test_a_bad_argument_is_refused_in_one_line(
    script: str, argv: list[str], message: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    main = importlib.import_module(f"benchmarks.{script}").main
    monkeypatch.setattr(sys, "argv", [f"{script}.py", *argv])
    with pytest.raises(SystemExit) as stop:
        main()
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert message in err
    assert len(err.splitlines()) == 2


def _oracle_results(folder: Path, trials: list[dict[str, object]]) -> str:
    """A results file as regime_oracle.py writes it: its setting names no policy."""
    path = folder / "oracle.json"
    path.write_text(
        json.dumps({"setting": {"regime": "close", "spread_m": 150.0, "knows": "present"}, "trials": trials})
    )
    return str(path)


def test_river_sides_refuses_to_trace_an_oracle_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # regime_oracle.py writes results capture_runs.py can compare, but its setting cannot be replayed
    oracle = _oracle_results(tmp_path, [{"seed": 1, "captured": True, "first_sighting_s": 2.0}])
    monkeypatch.setattr(sys, "argv", ["river_sides.py", oracle, "--trace"])
    with pytest.raises(SystemExit) as stop:
        importlib.import_module("benchmarks.river_sides").main()
    assert stop.value.code == 2
    assert "--trace replays capture_runs.py settings" in capsys.readouterr().err


def test_river_sides_groups_an_oracle_file_by_the_seeds_own_target(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    oracle = _oracle_results(
        tmp_path,
        [
            {"seed": 1, "captured": True, "first_sighting_s": 2.0},
            {"seed": 2, "captured": False, "first_sighting_s": None},
            {"seed": 3, "captured": False, "first_sighting_s": 40.0},
        ],
    )
    monkeypatch.setattr(sys, "argv", ["river_sides.py", oracle])
    importlib.import_module("benchmarks.river_sides").main()
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(",")[0] for line in lines] == [
        "target mostly east of the river",
        "target mostly west of the river",
    ]
    trials = sum(int(line.split(", ")[1].split(" trials")[0]) for line in lines)
    assert trials == 3
