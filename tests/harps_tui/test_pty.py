"""End to end in a real pseudo-terminal: start ``harps``, type a sketch and a statement, hang up
(as an SSH drop does) and check that the session's MCAP file is complete and holds both."""

from __future__ import annotations

import fcntl
import os
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

from analysis.session_log import load_session


class Terminal:
    """A child process on a pty of a given size, its output drained in a thread."""

    def __init__(self, argv: list[str], cwd: Path, columns: int = 120, rows: int = 40) -> None:
        self.master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
        env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(columns), "LINES": str(rows)}
        self.proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env,
                                     start_new_session=True, close_fds=True)
        os.close(slave)
        self.output = bytearray()
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except OSError:
                return
            if not chunk:
                return
            self.output += chunk

    def wait_for(self, text: bytes, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.output:
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.1)
        return False

    def type(self, text: str) -> None:
        for ch in text:  # a typist, not a paste
            os.write(self.master, ch.encode())
            time.sleep(0.005)
        os.write(self.master, b"\r")


def test_typed_sketch_and_statement_survive_a_hangup(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    term = Terminal([sys.executable, "-m", "harps_tui", "--seed", "5", "--log-dir", str(logs)], cwd=tmp_path)
    try:
        assert term.wait_for(b"telemetry", timeout=120), term.output[-2000:]
        assert term.wait_for(b"fly to", timeout=120), "the planner never made a first decision"
        term.type("sketch Pond 215,330 300,300 330,230 240,190")
        assert term.wait_for(b"sketch 'Pond' added", timeout=30)
        term.type("target is not north of Pond")
        assert term.wait_for(b"told the robot", timeout=30)
        time.sleep(1.0)
        term.proc.send_signal(signal.SIGHUP)
        assert term.proc.wait(timeout=30) is not None
    finally:
        if term.proc.poll() is None:
            term.proc.kill()
        os.close(term.master)
    files = list(logs.glob("session-*-seed5.mcap"))
    assert len(files) == 1
    frames = load_session(files[0])
    info = frames["session"].iloc[0]
    assert not info["cut"] and info["footer"]  # finished properly: summary and footer written
    assert frames["harps/trial/end"]["reason"].tolist() == ["stopped"]
    assert frames["harps/sketch"]["label"].tolist() == ["Pond"]
    assert frames["harps/statement"]["text"].tolist() == ["Target is not North of Pond"]
    assert {"sketch Pond 215,330 300,300 330,230 240,190", "target is not north of Pond"} <= set(
        frames["harps/command"]["text"])
    assert frames["harps/drone"].index.max() > 0  # the clock ran
