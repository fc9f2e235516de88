"""End to end in a real pseudo-terminal: start ``harps``, type a sketch and a statement, hang up
(as an SSH drop does) and check that the session's MCAP file is complete and holds both; and
read the bytes the console and the replay write, to check that text from a log, a scenario or
the operator never reaches the terminal as escape sequences."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from harps.analysis.session_log import load_session
from tests.support.hostile_text import FILE_TEXT, SHOWN, hostile_trial, injected
from tests.support.paths import REPOSITORY
from tests.support.pseudo_terminal import PseudoTerminal

ROOT = REPOSITORY
PASTE_START, PASTE_END = b"\x1b[200~", b"\x1b[201~"
"""Bracketed paste: how a terminal hands a pasted text to the application."""


def test_typed_sketch_and_statement_survive_a_hangup(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    term = PseudoTerminal([sys.executable, "-m", "harps", "--seed", "5", "--log-dir", str(logs)], cwd=tmp_path)
    try:
        assert term.wait_for(b"telemetry", timeout=120), term.since(0.0)[-2000:]
        assert term.wait_for(b"fly to", timeout=120), "the planner never made a first decision"
        term.type("sketch Pond 215,330 300,300 330,230 240,190")
        assert term.wait_for(b"sketch 'Pond' added", timeout=30)
        term.type("target is not north of Pond")
        assert term.wait_for(b"told the robot", timeout=30)
        time.sleep(1.0)
        term.proc.send_signal(signal.SIGHUP)
        assert term.proc.wait(timeout=30) is not None
    finally:
        term.close()
    files = list(logs.glob("session-*-seed5.mcap"))
    assert len(files) == 1
    frames = load_session(files[0])
    info = frames["session"].iloc[0]
    assert not info["cut"]
    assert info["footer"]
    assert frames["harps/trial/end"]["reason"].tolist() == ["stopped"]
    assert frames["harps/sketch"]["label"].tolist() == ["Pond"]
    assert frames["harps/statement"]["text"].tolist() == ["Target is not North of Pond"]
    assert {"sketch Pond 215,330 300,300 330,230 240,190", "target is not north of Pond"} <= set(
        frames["harps/command"]["text"]
    )
    assert frames["harps/drone"].index.max() > 0  # the clock ran


def test_replay_of_a_hostile_log_shows_its_text_and_obeys_none_of_it(tmp_path: Path) -> None:
    """Sketch label, statements, questions, mode, scenario and file name all carry escapes."""
    log = hostile_trial(tmp_path / f"odd{FILE_TEXT}.mcap")
    term = PseudoTerminal([sys.executable, "-m", "harps", "replay", str(log), "--speed", "64"], cwd=tmp_path)
    try:
        assert term.wait_for(f"odd{SHOWN}".encode(), timeout=60), term.since(0.0)[-2000:]  # the status line
        term.write(b" \x1b[H")  # pause, back to the start
        for _ in range(4):  # the moments from t = 0 on, each notified with its text: the sketch's label first
            term.write(b"n")
            time.sleep(0.3)
        # the sketch's moment, notified (the toast wraps after it); waited for, not slept for, on a busy machine
        assert term.wait_for("Pond␛".encode(), timeout=30)
        term.write(b"\x1b[F")  # End: every sketch, statement and answer on the screen
        time.sleep(1.0)
        term.write(b"q")
        assert term.proc.wait(timeout=30) == 0
    finally:
        term.close()
    output = term.since(0.0)
    assert injected(output) == []
    assert b"MAP: the embedded valley is shown" in output  # the scenario's name was quoted
    assert "Pond␛".encode() in output  # the sketch's moment, notified (the toast wraps after it)


def test_console_names_pasted_escapes_and_a_typed_c1_reach_no_terminal(tmp_path: Path) -> None:
    """Scenario, region and camera names with escapes; a C1 CSI typed and escapes pasted in a label."""
    log = tmp_path / "hostile.mcap"
    term = PseudoTerminal([sys.executable, "-m", "tests.support.hostile_console", str(log)], cwd=ROOT)
    try:
        assert term.wait_for(f"valley{SHOWN}".encode(), timeout=120), term.since(0.0)[-2000:]  # the status line
        assert term.wait_for(b"fly to", timeout=120), "the planner never made a first decision"
        term.type("cam 1")
        assert term.wait_for(b"camera 1: ", timeout=30)
        term.type("sketch Weir\x9b31m 215,330 300,300 330,230 240,190")
        assert term.wait_for(b"sketch 'Weir31m' added", timeout=30)  # the typed C1 is a key, not a character
        pasted = "sketch Mill\x9b31m\u202eX 100,100 200,100 200,200 100,200"
        term.write(PASTE_START + pasted.encode() + PASTE_END)
        assert term.wait_for("Mill\ufffd31m\ufffdX".encode(), timeout=30)  # the command line shows what it holds
        term.write(b"\r")
        assert term.wait_for(b"contains U+009B", timeout=30)  # refused, saying which character
        term.write(b"\x15")  # Ctrl+U: clear the refused line, which stays for correcting
        time.sleep(0.3)
        term.type("legend")  # the regions by name
        assert term.wait_for(b"Map legend", timeout=30)
        assert term.wait_for(f"Town{SHOWN}".encode(), timeout=30)  # the legend names the regions
        time.sleep(0.5)
        term.write(b"\x1b")
        time.sleep(0.5)
        term.proc.send_signal(signal.SIGHUP)
        assert term.proc.wait(timeout=30) is not None
    finally:
        term.close()
    output = term.since(0.0)
    assert injected(output) == []
    assert f"Town{SHOWN}".encode() in output  # the legend and the telemetry name the regions
    assert load_session(log)["harps/sketch"]["label"].tolist() == ["Weir31m"]
