"""Run a command (the console) on a pseudo-terminal of a given size: for the end-to-end test and
the console benchmark, which need real terminal output and real key input."""

from __future__ import annotations

import fcntl
import os
import signal
import struct
import subprocess
import termios
import threading
import time
from pathlib import Path


class PseudoTerminal:
    """A child process on a pty; its output is drained in a thread with arrival times."""

    def __init__(self, argv: list[str], cwd: str | Path, columns: int = 120, rows: int = 40) -> None:
        self.master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
        # COLUMNS and LINES win over the pty's size in Textual: a test runner's own (pytest-xdist
        # workers inherit 80 x 24) would lay the console out for another terminal
        env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(columns), "LINES": str(rows)}
        self.proc = subprocess.Popen(
            argv, stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env, start_new_session=True
        )
        os.close(slave)
        self.chunks: list[tuple[float, bytes]] = []
        """(perf_counter at arrival, bytes) of everything the child wrote."""
        self.lock = threading.Lock()
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        while True:
            try:
                data = os.read(self.master, 65536)
            except OSError:
                return
            if not data:
                return
            with self.lock:
                self.chunks.append((time.perf_counter(), data))

    def since(self, t0: float) -> bytes:
        """Output that arrived at or after ``t0`` (perf_counter)."""
        with self.lock:
            return b"".join(d for t, d in self.chunks if t >= t0)

    def first_arrival(self, text: bytes, t0: float) -> float | None:
        """When the first chunk at or after ``t0`` containing ``text`` arrived."""
        with self.lock:
            return next((t for t, d in self.chunks if t >= t0 and text in d), None)

    def bytes_between(self, t0: float, t1: float) -> int:
        with self.lock:
            return sum(len(d) for t, d in self.chunks if t0 <= t < t1)

    def wait_for(self, text: bytes, timeout: float) -> bool:
        """Wait until ``text`` has been written (False on timeout or when the child exits first)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.since(0.0):
                return True
            if self.proc.poll() is not None:
                return text in self.since(0.0)
            time.sleep(0.05)
        return False

    def write(self, data: bytes) -> None:
        os.write(self.master, data)

    def type(self, text: str, enter: bool = True) -> None:
        """Type like a person (one key at a time, not a paste)."""
        for ch in text:
            os.write(self.master, ch.encode())
            time.sleep(0.005)
        if enter:
            os.write(self.master, b"\r")

    def close(self) -> None:
        """Hang up (SIGHUP) and wait for the child; kill it if it does not go."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGHUP)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        os.close(self.master)
