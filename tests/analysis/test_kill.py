"""A trial killed with SIGKILL stays analysable, marked cut, with data up to a few seconds before the kill."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from harps.analysis import load_session, metrics_table
from tests.support.paths import REPOSITORY

# The child runs a real trial into a log, printing the simulated time after every second it logged.
CHILD = """
import sys, time
from harps.core.mission.recording import Recorder
from harps.core.domain.scenario import load_scenario
from harps.core.mission.session import Session, SessionConfig
scenario = load_scenario("default")
session = Session(scenario, SessionConfig(human="none").with_budget(2000, 2000), seed=2)
rec = Recorder(sys.argv[1], {"scenario": "default", "seed": "2"}, time.time_ns(),
               roads=(scenario.node_array, scenario.edge_array))
while not session.finished:
    for event in session.step():
        rec.write(event)
    print(session.time, flush=True)
"""


def test_sigkill_leaves_an_analysable_cut_log(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    root = REPOSITORY
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], cwd=root, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    deadline = time.monotonic() + 120
    line = ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line or float(line) >= 60.0:
            break
    assert line, "the trial ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    reached = float(line)
    for rest in proc.stdout:  # seconds logged between our read and the kill
        reached = float(rest)
    proc.wait(timeout=30)
    frames = load_session(path)
    meta = frames["session"].iloc[0]
    assert bool(meta["cut"])
    last = float(frames["harps/drone"].index.max())
    print(f"killed at {reached:.1f} s simulated, log reaches {last:.1f} s")
    assert reached - 6.0 <= last <= reached  # at most the open 4 KiB chunk, about five simulated seconds
    row = metrics_table([path]).iloc[0]
    assert bool(row["cut"])
    assert row["decisions"] >= 1
