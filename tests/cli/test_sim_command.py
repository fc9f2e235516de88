"""`harps sim`: the summary contract, a repeatable trial, its log, bad input, and SIGTERM."""

from __future__ import annotations

import json
import re
import signal
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import build_parser, main
from harps.cli.sim_command import session_config
from tests.support.mcap_summary import summary_of
from tests.support.paths import REPOSITORY
from tests.support.stopping import end_reasons, stop_mid_trial

SUMMARY_KEYS = {
    "captured",
    "time_to_capture_s",
    "first_sighting_s",
    "decisions",
    "questions",
    "answers",
    "sketches",
    "seed",
    "file",
}
QUICK = ["--sims", "100", "--particles", "1000"]


def last_json(text: str) -> dict[str, Any]:
    result: dict[str, Any] = json.loads(text)  # --json: stdout is the one JSON object, nothing else
    return result


def test_sim_prints_the_same_summary_twice_and_logs_it(tmp_path: Path, capsys) -> None:
    out = tmp_path / "trial.mcap"
    argv = ["sim", "--seed", "4", *QUICK, "--sketch-interval", "20", "--out", str(out), "--json"]
    assert main(argv) == 0
    first = last_json(capsys.readouterr().out)
    assert main(argv) == 0
    second = last_json(capsys.readouterr().out)
    assert first == second
    assert set(first) >= SUMMARY_KEYS
    assert first["file"] == str(out)
    assert first["seed"] == 4
    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        topics = {c.topic for c in summary.channels.values()}
        messages = [(c.topic, json.loads(m.data)) for _, c, m in reader.iter_messages()]
    assert {
        "/harps/trial/start",
        "/harps/trial/end",
        "/harps/drone",
        "/harps/truth",
        "/harps/decision",
        "/belief/grid",
        "/drone/fix",
        "/scene/map",
        "/scene/drone",
        "/scene/target",
        "/log",
    } <= topics
    end = [d for t, d in messages if t == "/harps/trial/end"]
    assert len(end) == 1
    assert end[0]["captured"] == first["captured"]
    assert end[0]["decisions"] == first["decisions"]
    assert sum(t == "/harps/decision" for t, _ in messages) == first["decisions"]
    assert sum(t == "/harps/sketch" for t, _ in messages) == first["sketches"]


def test_default_log_name_depends_on_the_settings_not_the_clock(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "--seed", "1", *QUICK, "--human", "none", "--json"]) == 0
    a = last_json(capsys.readouterr().out)["file"]
    assert main(["sim", "--seed", "1", *QUICK, "--human", "sim", "--json"]) == 0
    b = last_json(capsys.readouterr().out)["file"]
    assert a.startswith("logs/sim-seed1-")
    assert a.endswith(".mcap")
    assert a != b
    assert (tmp_path / a).exists()


def test_bad_sim_input_exits_2_with_a_message(tmp_path: Path, capsys) -> None:
    assert main(["sim", "--out", str(tmp_path / "x.txt")]) == EXIT_USAGE
    assert "must end in .mcap" in capsys.readouterr().err
    assert main(["sim", "--scenario", str(tmp_path / "missing.toml")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "missing.toml" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--policy", "random", "--planner", "blind"],
            "--policy random decides without the planner: leave out --planner",
        ),
        (
            ["--policy", "heuristic", "--sims", "7", "--tie-break", "none"],
            "leave out --tie-break, --sims",
        ),
        (["--policy", "clairvoyant", "--no-close-search"], "leave out --no-close-search"),
        (["--human", "none", "--mode", "active", "--accuracy", "0.3"], "leave out --mode, --accuracy"),
        (["--human", "none", "--assumed-accuracy", "0.7"], "no operator to set: leave out --assumed-accuracy"),
        (["--sims", "1000001"], "from 1 to 1,000,000, got 1000001"),
        (["--particles", "99999999999"], "from 1 to 1,000,000, got 99999999999"),
    ],
)
def test_options_a_trial_would_not_use_are_refused(argv: list[str], message: str, capsys) -> None:
    # Refused, not recorded: a random walk logged as "planner: blind" would mislead its reader.
    code: int | str | None
    try:
        code = main(["sim", *argv])
    except SystemExit as stop:  # a value argparse refuses exits from the parser itself
        code = stop.code
    assert code == EXIT_USAGE
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_finish_the_log(tmp_path: Path, signum: int) -> None:
    out = tmp_path / "stopped.mcap"
    args = ["sim", "--seed", "2", "--human", "none", "--sims", "3000", "--out", str(out), "--json"]
    done = stop_mid_trial(args, out, signum)
    assert done.returncode == 128 + signum, done.stderr
    assert f"{signal.Signals(signum).name} received: trial stopped, log finished" in done.stderr
    summary = last_json(done.stdout)
    assert summary["reason"] == "stopped"
    assert not summary["captured"]
    assert end_reasons(out) == ["stopped"]


def test_analyze_reproduces_the_sim_summary(tmp_path: Path, capsys) -> None:
    out = tmp_path / "trial.mcap"
    assert main(["sim", "--seed", "3", *QUICK, "--sketch-interval", "20", "--out", str(out), "--json"]) == 0
    summary = last_json(capsys.readouterr().out)
    assert main(["analyze", str(out), "--json"]) == 0
    row = last_json(capsys.readouterr().out)["trials"][0]
    for key in ("captured", "decisions", "questions", "answers", "statements", "sketches", "seed"):
        assert row[key] == summary[key], key
    if summary["captured"]:
        assert row["time_to_capture_s"] == pytest.approx(summary["time_to_capture_s"], abs=1e-6)
    # The session's first sighting is the log's truth, and a capture is always seen first.
    assert summary["first_sighting_s"] is not None or not summary["captured"]
    if summary["first_sighting_s"] is None:
        assert row["first_sighting_s"] is None
    else:
        assert row["first_sighting_s"] == pytest.approx(summary["first_sighting_s"], abs=1e-6)
        assert not summary["captured"] or summary["first_sighting_s"] <= summary["time_to_capture_s"]
    assert row["cut"] is False
    assert row["consistent"] is True
    channels = {c.topic for c in summary_of(out).channels.values()}
    documented = set(re.findall(r"^\| `(/[^`]+)` \|", (REPOSITORY / "docs" / "topics.md").read_text(), re.M))
    console_only = {"/harps/command", "/harps/camera", "/harps/survey", "/harps/sketch/retired"}
    assert console_only <= documented
    assert channels == documented - console_only  # every other documented topic is in the file, even if empty


def test_markup_in_the_log_path_is_shown_as_typed(tmp_path: Path, capsys, monkeypatch) -> None:
    """``[/]`` would end a markup tag that was never opened, and ``[bold]`` would vanish."""
    monkeypatch.setenv("COLUMNS", "400")  # the table keeps the path on one line
    out = tmp_path / "x[/]" / "t[bold].mcap"
    assert main(["sim", "--seed", "1", *QUICK, "--human", "none", "--out", str(out), "--json"]) == 0
    printed = capsys.readouterr()
    assert last_json(printed.out)["file"] == str(out)
    assert out.exists()
    assert str(out) in printed.err.splitlines()[-2]  # the table's log row, as typed, on stderr beside --json


def test_no_close_search_reaches_the_session_settings_and_their_record() -> None:
    parser = build_parser()
    default = session_config(parser.parse_args(["sim", *QUICK]))
    off = session_config(parser.parse_args(["sim", *QUICK, "--no-close-search"]))
    assert default.close_search is not None
    assert default.close_search.tree_depth == 3
    assert off.close_search is None
    assert off.to_dict()["close_search"] is None
    assert default.to_dict()["close_search"] == {"spread_m": 150.0, "tree_depth": 3, "budget_factor": 3.0}


def test_tie_break_reaches_the_session_settings_and_their_record() -> None:
    parser = build_parser()
    assert session_config(parser.parse_args(["sim", *QUICK])).tie_break == "sighting"
    plain = session_config(parser.parse_args(["sim", *QUICK, "--tie-break", "none"]))
    assert plain.tie_break == "none"
    assert plain.to_dict()["tie_break"] == "none"
