"""A headless command stopped by a signal mid-trial, as a job scheduler or a dropped SSH session
stops it: shared by the ``harps sim`` and ``harps script`` tests."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

UNDER_WAY_BYTES = 20_000
"""Log size at which the trial is under way (past its first simulated seconds, short of its end)."""


def stop_mid_trial(args: list[str], out: Path, signum: int) -> subprocess.CompletedProcess[str]:
    """Run ``python -m harps ARGS`` (which writes its log to ``out``), send ``signum`` once the log
    has grown to ``UNDER_WAY_BYTES``, and wait for the process to end."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "harps", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < UNDER_WAY_BYTES):
        time.sleep(0.05)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def end_reasons(log: Path) -> list[str]:
    """The reasons of the log's trial-end messages, read by the seeking reader (which needs the
    file's footer: a file cut by the kill would fail here)."""
    with log.open("rb") as f:
        reader = make_reader(f)
        return [json.loads(m.data)["reason"] for _, _c, m in reader.iter_messages(topics=["/harps/trial/end"])]
