"""End to end in a real pseudo-terminal: start ``harps``, type a sketch and a statement, hang up
(as an SSH drop does) and check that the session's MCAP file is complete and holds both."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from harps.analysis.session_log import load_session
from tests.pseudo_terminal import PseudoTerminal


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
    assert not info["cut"] and info["footer"]  # finished properly: summary and footer written
    assert frames["harps/trial/end"]["reason"].tolist() == ["stopped"]
    assert frames["harps/sketch"]["label"].tolist() == ["Pond"]
    assert frames["harps/statement"]["text"].tolist() == ["Target is not North of Pond"]
    assert {"sketch Pond 215,330 300,300 330,230 240,190", "target is not north of Pond"} <= set(
        frames["harps/command"]["text"]
    )
    assert frames["harps/drone"].index.max() > 0  # the clock ran
