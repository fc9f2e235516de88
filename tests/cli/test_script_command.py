"""``harps script``: the format's mistakes are reported by line with exit 2; the example script runs
the real console headless and gives the same log twice; a stop signal finishes the log."""

from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any

import pytest

from harps.analysis.session_log import load_session
from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.console.script import ScriptError, parse_script
from tests.support.paths import REPOSITORY
from tests.support.stopping import end_reasons, stop_mid_trial

EXAMPLE = REPOSITORY / "examples" / "operator.harps"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("wait", "line 1: 'wait S' takes one non-negative number"),
        ("wait -3", "non-negative"),
        ("type", "line 1: 'type' needs the text"),
        ("keys", "needs at least one key name"),
        ("until 30", "write 'until end'"),
        ("answer sometimes", "answer policy must be one of yes, no, dontknow, truth, never"),
        ("answer truth accuracy", "unknown answer option"),
        ("answer truth delay=soon", "delay must be a number"),
        ("survey 1 2 3", "takes the 14 answers"),
        ("wait 1\nseed 4", "line 2: 'seed' must come before"),
        ("seed four", "seed must be a whole number"),
        ("# a comment\n\njump 3", "line 3: unknown instruction 'jump'"),
        ('keys "', "line 1: No closing quotation"),
        ("wait nan", "finite"),
        ("answer yes delay=inf", "finite"),
        ("seed ²", "whole number"),
    ],
)
def test_script_mistakes_name_the_line(text: str, message: str) -> None:
    with pytest.raises(ScriptError) as err:
        parse_script(text)
    assert message in str(err.value)


def test_the_example_parses() -> None:
    script = parse_script(EXAMPLE.read_text())
    assert script.seed == 3
    assert script.mode == "both"
    assert [s.verb for s in script.steps][:2] == ["answer", "type"]
    assert script.steps[1].args == ("v 905 690",)


def test_cli_reports_a_bad_script_and_a_missing_file_with_exit_2(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.harps"
    bad.write_text("wait 2\nfly away\n")
    assert main(["script", str(bad)]) == EXIT_USAGE
    assert "bad.harps: line 2: unknown instruction 'fly'" in capsys.readouterr().err
    assert main(["script", str(tmp_path / "none.harps")]) == EXIT_USAGE
    assert "no such file" in capsys.readouterr().err
    early = tmp_path / "early.harps"
    early.write_text("survey 1 1 1 1 1 1 1 1 1 1 1 1 1 1\n")
    assert main(["script", str(early), "--out", str(tmp_path / "e.mcap")]) == EXIT_USAGE
    assert "the survey comes after the trial" in capsys.readouterr().err


def _payloads(path: Path) -> dict[str, list[dict[str, Any]]]:
    frames = load_session(path)
    out = {}
    for key, frame in frames.items():
        if key in ("session", "log") or frame.empty:
            continue
        wall_clock = ("session", "elapsed_s", "log_time")
        frame = frame.drop(columns=[c for c in wall_clock if c in frame.columns])
        out[key] = json.loads(frame.reset_index().to_json(orient="records", default_handler=str))
    return out


def test_the_example_script_runs_the_console_and_repeats_exactly(tmp_path: Path, capsys) -> None:
    runs = []
    for name in ("a.mcap", "b.mcap"):
        assert main(["script", str(EXAMPLE), "--out", str(tmp_path / name), "--json"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert {k: v for k, v in runs[0].items() if k != "file"} == {k: v for k, v in runs[1].items() if k != "file"}
    summary = runs[0]
    assert summary["human"] == "operator"
    assert summary["survey"] is True
    assert summary["seed"] == 3
    assert summary["sketches"] == 3
    assert summary["statements"] == 2
    a, b = _payloads(tmp_path / "a.mcap"), _payloads(tmp_path / "b.mcap")
    assert a == b
    commands = [row["text"] for row in a["harps/command"]]
    assert commands[:5] == ["v 905 690", "v 962 690", "v 965 722", "v 910 735", "done Pond"]
    assert "cam 2" in commands  # key 2 on the map
    assert all(row["accepted"] for row in a["harps/command"])
    assert [row["label"] for row in a["harps/sketch"]] == ["Pond", "Woods", "Field"]
    assert len(a["harps/survey"]) == 14


def test_a_script_drives_the_quit_confirmation(tmp_path: Path, capsys) -> None:
    script = tmp_path / "quit.harps"
    script.write_text("seed 3\nwait 4\nkeys ctrl+q n\nwait 3\nkeys ctrl+c y\n")
    assert main(["script", str(script), "--out", str(tmp_path / "q.mcap"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["reason"] == "stopped"
    end = load_session(tmp_path / "q.mcap")["harps/trial/end"]
    assert end["reason"].tolist() == ["stopped"]
    assert 7.0 <= float(end.index[0]) < 8.0


def test_a_script_draws_a_sketch_with_mouse_clicks(tmp_path: Path, capsys) -> None:
    script = tmp_path / "mouse.harps"
    script.write_text(
        "seed 3\nclick 905 690\nkeys escape space\nclick 962 690\nclick 965 722\nclick 910 735\n"
        "type done Pond\nwait 2\n"
    )
    assert main(["script", str(script), "--out", str(tmp_path / "m.mcap"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sketches"] == 1
    sketch = load_session(tmp_path / "m.mcap")["harps/sketch"]
    points = sketch["points"].iloc[0]
    assert len(points) == 8
    assert abs(points[0] - 905) < 15
    assert abs(points[1] - 690) < 30
    bad = tmp_path / "off.harps"
    bad.write_text("click 5000 10\n")
    assert main(["script", str(bad), "--out", str(tmp_path / "o.mcap")]) == EXIT_USAGE
    assert "5000, 10 is off the map" in capsys.readouterr().err


def test_sigterm_stops_the_script_and_finishes_the_log(tmp_path: Path) -> None:
    """Seed 1 under ``wait 600`` runs to a capture at 530 s; stopped well before it, the trial
    ends "stopped", the log is complete and the exit code names the signal, as for ``harps sim``
    (whose tests send SIGHUP too: the two commands share the handler)."""
    signum = signal.SIGTERM
    script = tmp_path / "long.harps"
    script.write_text("wait 600\n")
    out = tmp_path / "stopped.mcap"
    done = stop_mid_trial(["script", str(script), "--seed", "1", "--out", str(out), "--json"], out, signum)
    assert done.returncode == 128 + signum, done.stderr
    assert f"{signal.Signals(signum).name} received: trial stopped, log finished" in done.stderr
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["reason"] == "stopped"
    assert not summary["captured"]
    assert summary["duration_s"] < 530
    assert end_reasons(out) == ["stopped"]


def test_the_readmes_first_mission_wins(tmp_path: Path, capsys) -> None:
    """The walkthrough a newcomer follows: every command the script types is one the README's
    "Your first mission" tells them to type, and played on its seed the mission captures."""
    script = REPOSITORY / "examples" / "first-mission.harps"
    readme = (REPOSITORY / "README.md").read_text()
    walkthrough = readme[readme.index("## Your first mission") : readme.index("## Where next")]
    typed = [line.removeprefix("type ") for line in script.read_text().splitlines() if line.startswith("type ")]
    assert typed
    for command in typed:
        assert f"`{command}`" in walkthrough, command
    seed = parse_script(script.read_text()).seed
    assert f"--seed {seed}" in walkthrough
    assert main(["script", str(script), "--out", str(tmp_path / "first.mcap"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["captured"] is True
    assert summary["answers"] > 0
