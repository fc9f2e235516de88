"""``harps analyze`` over console sessions grouped by mode (the paper's Table III): capture, time to
capture, workload and trust per mode, and the tests against the robot alone."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

from harps.analysis.mode_table import mode_table, wants_mode_table
from harps.analysis.report import analyze
from harps.cli.main import main
from harps.console.controller import ConsoleSession
from harps.core.mission.modes import Mode
from harps.core.mission.session import SessionConfig
from harps.core.mission.survey import SURVEY_ITEMS
from harps.core.mission.trial import TrialSpec

QUICK = {"simulations": 200, "particles": 2000}


def _session(folder: Path, mode: Mode, seed: int, survey: list[float | None] | None) -> None:
    spec = TrialSpec(seed=seed, session=SessionConfig(mode=mode, human="operator").with_budget(**QUICK))
    live = ConsoleSession(spec.load(), spec, folder / f"{mode}-{seed}.mcap", start_ns=0)
    if mode != "robot":
        live.execute("sketch Pond 215,330 300,300 330,230 240,190")
    live.run_for(120)
    if survey is not None:
        live.answer_survey(list(zip(SURVEY_ITEMS, survey, strict=False)))
    live.close()


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("modes")
    low: list[float | None] = [*([1.0] * 6), 5.0, 5.0, 5.0, None, 4.0, 4.0, 4.0, 4.0]
    high: list[float | None] = [*([4.0] * 6), *([2.0] * 8)]
    for seed in (1, 2):
        _session(out, "active", seed, low if seed == 1 else high)
        _session(out, "both", seed, low)
        _session(out, "robot", seed, None)
    return out


def test_sessions_group_by_mode_with_the_papers_figures(folder: Path) -> None:
    table, _ = analyze([folder])
    assert wants_mode_table(table)
    modes = mode_table(table).set_index("mode")
    assert list(modes.index) == ["active", "both", "robot"]  # the paper's order, modes present only
    assert (modes["n"] == 2).all()
    active = table[table["mode"] == "active"]
    assert modes.loc["active", "capture_rate"] == active["captured"].astype(bool).mean()
    # workload: RTLX means 1 and 4 -> 2.5 +- 1.5; trust: (5*3 + 4*4)/7 and 2 -> mean and s.e.
    assert modes.loc["active", "rtlx_mean"] == pytest.approx(2.5)
    assert modes.loc["active", "rtlx_se"] == pytest.approx(1.5)
    trust = [31 / 7, 2.0]
    assert modes.loc["active", "trust_mean"] == pytest.approx(sum(trust) / 2)
    assert modes.loc["active", "trust_se"] == pytest.approx(abs(trust[0] - trust[1]) / 2)
    assert modes.loc["both", "rtlx_se"] == pytest.approx(0.0)
    assert math.isnan(modes.loc["robot", "rtlx_mean"])
    assert modes.loc["robot", "rtlx_n"] == 0
    assert math.isnan(modes.loc["robot", "p_binomial_vs_robot"])
    robot_rate = table[table["mode"] == "robot"]["captured"].astype(bool).mean()
    both = table[table["mode"] == "both"]["captured"].astype(bool)
    if 0 < robot_rate < 1:
        expected = stats.binomtest(int(both.sum()), len(both), robot_rate).pvalue
        assert modes.loc["both", "p_binomial_vs_robot"] == pytest.approx(expected)
    captured = table[table["captured"].astype(bool)]
    for mode, group in captured.groupby("mode"):
        assert modes.loc[mode, "ttc_mean_s"] == pytest.approx(group["time_to_capture_s"].mean())


def test_analyze_prints_the_mode_table_and_writes_modes_csv(folder: Path, tmp_path: Path, capsys) -> None:
    assert main(["analyze", str(folder), "--out", str(tmp_path / "out"), "--json"]) == 0
    printed = capsys.readouterr()
    assert "by mode (the paper's Table III)" in printed.err
    assert "workload (RTLX)" in printed.err
    line = json.loads(printed.out)
    assert [row["mode"] for row in line["modes"]] == ["active", "both", "robot"]
    written = pd.read_csv(tmp_path / "out" / "modes.csv")
    assert list(written["mode"]) == ["active", "both", "robot"]
    assert "rtlx" in line["trials"][0]
    assert "mdmt_trust" in line["trials"][0]


def test_one_mode_of_headless_trials_gets_no_mode_table() -> None:
    table = pd.DataFrame({"mode": ["both", "both"], "human": ["sim", "sim"], "error": [None, None]})
    assert not wants_mode_table(table)


def test_conditions_keep_simulated_humans_and_robots_alone_apart_and_cut_sessions_out() -> None:
    from harps.analysis.mode_table import condition

    assert condition("both", "operator") == "both"
    assert condition("both", "none") == "robot"
    assert condition("active", "sim") == "active (sim)"
    assert condition("robot", "operator") == "robot"
    table = pd.DataFrame(
        {
            "mode": ["both", "both", "both", "robot", "both"],
            "human": ["operator", "sim", "none", "operator", "operator"],
            "captured": [True, True, False, False, False],
            "time_to_capture_s": [100.0, 90.0, math.nan, math.nan, math.nan],
            "cut": [False, False, False, False, True],
            "rtlx": [2.0, math.nan, math.nan, math.nan, 5.0],
            "mdmt_trust": [4.0, math.nan, math.nan, math.nan, 1.0],
            "error": [None] * 5,
        }
    )
    modes = mode_table(table).set_index("mode")
    assert list(modes.index) == ["both", "both (sim)", "robot"]
    assert modes.loc["both", "n"] == 1
    assert modes.loc["both", "cut"] == 1
    assert modes.loc["both", "rtlx_mean"] == 2.0
    assert modes.loc["robot", "n"] == 2
    assert modes.loc["robot", "captured"] == 0
    # the control never captured: a binomial test against rate 0 means nothing, Fisher still applies
    assert math.isnan(modes.loc["both", "p_binomial_vs_robot"])
    assert 0 < modes.loc["both", "p_fisher_vs_robot"] <= 1
