"""The `harps` command line contract: subcommands, exit codes, the bench JSON line."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import COMMANDS, build_parser, main
from harps.core.errors import SettingError
from harps.core.mission.session import SessionConfig

BENCH_KEYS = {
    "sims_per_s",
    "steps_per_s",
    "decision_ms_median",
    "update_ms_mean",
    "return_mean",
    "return_sem",
    "episodes",
}


def test_every_subcommand_has_a_handler() -> None:
    parser = build_parser()
    subcommands = next(a for a in parser._actions if a.dest == "command").choices
    assert subcommands is not None
    assert set(subcommands) == set(COMMANDS)


def test_no_subcommand_means_the_console_with_its_options(monkeypatch) -> None:
    seen: list[argparse.Namespace] = []

    def console(args: argparse.Namespace) -> int:
        seen.append(args)
        return 0

    monkeypatch.setitem(COMMANDS, "tui", console)
    assert main([]) == 0
    assert main(["--seed", "4", "--mode", "active"]) == 0
    assert (seen[0].command, seen[0].seed, seen[0].mode) == ("tui", None, "both")
    assert (seen[1].seed, seen[1].mode, seen[1].log_dir) == (4, "active", "logs")


def test_parser_knows_every_contract_option() -> None:
    parser = build_parser()
    args = parser.parse_args(
        [
            "sim",
            "--seed",
            "3",
            "--human",
            "none",
            "--accuracy",
            "0.9",
            "--availability",
            "0.8",
            "--assumed-accuracy",
            "0.7",
            "--sketch-interval",
            "30",
            "--planner",
            "blind",
            "--sims",
            "500",
            "--out",
            "a.mcap",
            "--json",
        ]
    )
    assert (args.seed, args.human, args.planner, args.sims, args.assumed_accuracy) == (3, "none", "blind", 500, 0.7)
    args = parser.parse_args(["tui", "--mode", "robot", "--speed", "2", "--log-dir", "d", "--seed", "1"])
    assert (args.mode, args.speed, args.log_dir) == ("robot", 2.0, "d")
    args = parser.parse_args(["study", "human", "--trials", "5", "--workers", "2", "--scheduler", "tcp://h:1"])
    assert (args.name, args.trials, args.workers) == ("human", 5, 2)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["bench", "--sims", "0"], "from 1 to 1,000,000"),
        (["bench", "--problem", "chess"], "invalid choice"),
        (["sim", "--accuracy", "1.5"], "between 0 and 1"),
        (["bench", "--episodes", "many"], "whole number"),
        (["frobnicate"], "invalid choice"),
        (["study", "human", "--tie-break", "densest"], "choose from 'none', 'centroid', 'sighting'"),
        (["study", "human", "--policy", "random"], "harps study: error: unrecognized arguments: --policy random\n"),
        (["study", "human", "--policy", "random"], "(see 'harps study --help')"),
        (["sim", "--bogus"], "harps sim: error: unrecognized arguments: --bogus\n(see 'harps sim --help')"),
        (["--verison"], "harps: error: unrecognized arguments: --verison\n(see 'harps --help')"),
        (["tui", "--bogus"], "harps tui: error: unrecognized arguments: --bogus\n(see 'harps tui --help')"),
    ],
)
def test_bad_input_gets_a_message_and_exit_2(argv, fragment, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == EXIT_USAGE
    err = capsys.readouterr().err
    assert fragment in err
    assert "Traceback" not in err


def test_bench_harps_gives_the_same_keys(capsys) -> None:
    argv = ["bench", "--problem", "harps", "--sims", "50", "--episodes", "1", "--particles", "500", "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= BENCH_KEYS
    assert result["problem"] == "harps"
    assert result["episodes"] == 1
    # every decision gets at least its budget: a plan made now, or a forecast of 50 per likely branch
    assert result["decisions"] >= 1
    assert result["simulations"] >= 50 * result["decisions"]
    assert result["settings"]["max_depth"] == 20
    assert result["update_ms_mean"] > 0


def test_bench_json_is_the_last_line(capsys) -> None:
    assert main(["bench", "--problem", "tiger", "--sims", "50", "--episodes", "3", "--particles", "200", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    result = json.loads(out[-1])
    assert set(result) >= BENCH_KEYS
    assert result["episodes"] == 3
    assert result["sims_per_s"] > 0
    assert result["decision_ms_median"] > 0


def test_python_dash_m_is_the_same_entry_point() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "harps", "replay", "x.mcap"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == EXIT_USAGE
    assert "harps replay: x.mcap: no such file" in done.stderr


def test_a_refusal_from_inside_a_command_is_one_line_and_exit_2(monkeypatch, capsys) -> None:
    def refuse(args: argparse.Namespace) -> int:
        raise SettingError("planner: simulations must be at least 1, got 0")

    monkeypatch.setitem(COMMANDS, "bench", refuse)
    assert main(["bench"]) == EXIT_USAGE
    assert capsys.readouterr().err == "harps bench: planner: simulations must be at least 1, got 0\n"


def test_the_consoles_sims_cap_its_planning_and_lower_its_floor() -> None:
    """The console plans for as long as each action takes: the batch budget is its floor, and
    ``--sims`` caps it (and is the floor too when it is lower than the batch budget)."""
    from harps.cli.tui_command import console_spec

    parser = build_parser()
    default = SessionConfig().simulations
    for sims, floor in ((None, default), (500, 500), (50 * default, default)):
        argv = ["tui", "--seed", "1"] + ([] if sims is None else ["--sims", str(sims)])
        spec = console_spec(parser.parse_args(argv))
        assert spec.session.simulations == floor
