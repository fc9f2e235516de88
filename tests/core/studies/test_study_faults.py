"""Studies under faults: two runs on one folder, a killed run's workers and files, a Dask cluster
that is misnamed, unreachable or left without workers."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from harps.analysis.report import session_files
from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.core.studies import runner
from harps.core.studies.catalogue import StudySettings, make_study
from harps.core.studies.runner import (
    SchedulerAddressError,
    SchedulerError,
    StudyBusyError,
    TrialTask,
    check_scheduler,
    read_result,
    run_tasks,
    study_lock,
    study_tasks,
)
from tests.support.paths import REPOSITORY

ROOT = REPOSITORY
TINY = StudySettings(simulations=30, particles=300, scenario="small")
QUICK = ["--sims", "30", "--particles", "300"]
STARTUP_S = 240.0
"""Only a bound on failure: with a cold numba cache a new process compiles the kernels first."""


def strip(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What must not depend on where or when a trial ran."""
    return [{k: v for k, v in r.items() if k not in ("wall_s", "planning_s", "file")} for r in results]


def tiny_tasks(folder: Path, trials: int = 1) -> list[TrialTask]:
    return study_tasks(make_study("human", TINY), trials, folder)


def harps(*words: str, new_session: bool = False) -> subprocess.Popen[bytes]:
    """``harps WORDS`` in a child process (output dropped)."""
    return subprocess.Popen(
        [sys.executable, "-m", "harps", *words],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=new_session,
    )


def wait_for(condition: Callable[[], bool], seconds: float, what: str) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.05)


def live_processes() -> list[tuple[int, int, int]]:
    """(pid, parent pid, session id) of every process that has not exited (zombies are done)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path("/proc", entry, "stat").read_text()
        except OSError:
            continue
        fields = stat.rpartition(")")[2].split()  # after the command name, which may hold spaces
        if fields[0] != "Z":
            found.append((int(entry), int(fields[1]), int(fields[3])))
    return found


# -- one run per folder ------------------------------------------------------------------------


def test_a_second_study_on_the_same_folder_is_refused_and_leaves_the_first_intact(tmp_path: Path, capsys) -> None:
    argv = ["study", "human", "--trials", "2", *QUICK, "--workers", "1", "--out", str(tmp_path)]
    folder = tmp_path / "human"
    first = harps(*argv)
    lock = folder / runner.LOCK_NAME

    def holds() -> bool:
        return lock.exists() and lock.read_text().strip() == str(first.pid)

    wait_for(holds, STARTUP_S, "the first study to take its folder")
    assert first.poll() is None, "the first study ended before the second could start"
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"harps study: another harps study (pid {first.pid}) is running in {folder}; "
        "wait for it to finish or choose another --out"
    ]
    assert first.wait(timeout=STARTUP_S + 120) == 0
    logs = session_files([folder])
    assert len(logs) == 10
    assert all(log.suffix == ".mcap" for log in logs)
    rows = (folder / "trials.csv").read_text().splitlines()
    assert len(rows) == 11
    assert main([*argv, "--json"]) == 0  # the first run's trials are all there: nothing to re-run
    report = json.loads(capsys.readouterr().out)
    assert report["ran"] == 0
    assert report["resumed"] == 10
    assert (folder / "trials.csv").read_text().splitlines() == rows


def test_the_lock_is_the_threads_own_and_another_thread_is_refused(tmp_path: Path) -> None:
    tasks = tiny_tasks(tmp_path)[:1]
    refused: list[BaseException] = []

    def other() -> None:
        try:
            run_tasks(tasks, workers=1)
        except StudyBusyError as exc:
            refused.append(exc)

    with study_lock(tmp_path):
        thread = threading.Thread(target=other)
        thread.start()
        thread.join()
        results, failures = run_tasks(tasks, workers=1)  # the holder itself may run trials
    assert len(refused) == 1
    assert f"(pid {os.getpid()}) is running in {tmp_path}" in str(refused[0])
    assert not failures
    assert len(results) == 1
    again, _ = run_tasks(tasks, workers=1)  # released: anyone may take it now
    assert again == results


def test_where_files_cannot_be_locked_a_run_goes_on_and_spares_other_runs_files(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(runner, "_try_lock", lambda fd: None)  # as on a mount without locks
    tasks = tiny_tasks(tmp_path)[:1]
    tasks[0].log.parent.mkdir(parents=True)
    other = tasks[0].log.with_name(f"{tasks[0].log.name}.999-abcd.part")
    other.write_bytes(b"maybe another run's trial, being written")
    with study_lock(tmp_path) as exclusive:
        assert exclusive is False
        results, failures = run_tasks(tasks, workers=1)
    assert not failures
    assert len(results) == 1
    assert other.exists()


# -- a trial's own files -----------------------------------------------------------------------


def test_a_killed_trials_leftovers_never_count_and_are_cleared(tmp_path: Path) -> None:
    reference, _ = run_tasks(tiny_tasks(tmp_path / "reference"), workers=1)
    tasks = tiny_tasks(tmp_path / "killed")
    first = tasks[0]
    first.log.parent.mkdir(parents=True)
    part = first.log.with_name(f"{first.log.name}.999-abcd.part")
    part.write_bytes(b"\x89MCAP0\r\n half a log")
    half = first.result_path.with_name(f"{first.result_path.name}.999-abcd.tmp")
    half.write_text('{"captured": tr')
    first.log.write_bytes(b"a log renamed in place by a run killed before its result")
    assert session_files([first.log.parent]) == [first.log]  # analysis never sees a log being written
    results, failures = run_tasks(tasks, workers=1)
    assert not failures
    assert strip(results) == strip(reference)
    assert not part.exists()
    assert not half.exists()
    assert sorted(p.name for p in first.log.parent.iterdir()) == [first.result_path.name, first.log.name]
    assert results[0]["file"] == str(first.log)


def test_a_trial_that_raises_leaves_no_log_and_no_result(tmp_path: Path, monkeypatch) -> None:
    def crash(spec: object, path: Path) -> dict[str, Any]:
        Path(path).write_bytes(b"the start of a log")
        raise RuntimeError("the trial broke")

    monkeypatch.setattr(runner, "run_trial", crash)
    tasks = tiny_tasks(tmp_path)[:1]
    results, failures = run_tasks(tasks, workers=1)
    assert results == []
    assert len(failures) == 1
    assert "the trial broke" in failures[0].error
    assert list(tasks[0].log.parent.iterdir()) == []
    assert read_result(tasks[0]) is None


# -- workers die with the run ------------------------------------------------------------------


def test_a_killed_study_takes_its_workers_and_the_resource_tracker_with_it(tmp_path: Path) -> None:
    study = harps(
        "study", "human", "--trials", "200", *QUICK, "--workers", "2", "--out", str(tmp_path), new_session=True
    )
    try:

        def session() -> list[tuple[int, int, int]]:
            return [p for p in live_processes() if p[2] == study.pid and p[0] != study.pid]

        def trials_running() -> bool:  # both workers started and at least one is writing a log
            return len([p for p in session() if p[1] == study.pid]) >= 3 and any(tmp_path.rglob("*.part"))

        wait_for(trials_running, STARTUP_S, "the pool's workers to start trials")
        study.send_signal(signal.SIGKILL)
        study.wait(timeout=10)
        results = set(tmp_path.rglob("*.json"))
        wait_for(lambda: not session(), 5, "the workers and the resource tracker to end")
        time.sleep(1.0)
        assert set(tmp_path.rglob("*.json")) == results  # nobody finishes a trial for the dead run
    finally:
        for pid, _, sid in live_processes():
            if sid == study.pid:
                os.kill(pid, signal.SIGKILL)


# The child watches its parent the portable way only (no Linux death signal), then reports ready.
WATCHED = """
import os, sys, time
from harps.core.studies import runner
runner.PARENT_POLL_S = 0.05
sys.platform = "elsewhere"
runner._die_with_parent(os.getppid())
print("ready", flush=True)
time.sleep(60)
"""
# The parent starts the watched child, waits for it to be ready, and ends: the child is orphaned.
PARENT = """
import subprocess, sys
child = subprocess.Popen(
    [sys.executable, "-c", sys.argv[1]], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
    text=True,
)
child.stdout.readline()
print(child.pid, flush=True)
"""


def test_a_worker_whose_parent_is_gone_ends_without_the_linux_signal() -> None:
    parent = subprocess.run(
        [sys.executable, "-c", PARENT, WATCHED], cwd=ROOT, capture_output=True, text=True, timeout=60, check=True
    )
    child = int(parent.stdout.strip())
    wait_for(lambda: all(p[0] != child for p in live_processes()), 5, "the orphaned worker to end")


# -- Dask --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "address",
    ["tcp://127.0.0.1:8786", "tcp://scheduler.lab:8786", "tls://10.0.0.5:8786", "tcp://[::1]:8786", "inproc://1/2/3"],
)
def test_dask_addresses_are_accepted(address: str) -> None:
    assert check_scheduler(address) == address


@pytest.mark.parametrize(
    ("address", "says"),
    [
        ("localhost:8786", "is not a Dask scheduler address"),
        ("tcp://localhost", "is not a Dask scheduler address"),
        ("http://host:8786", "is not a Dask scheduler address"),
        ("tcp://host:port", "the port must be a number from 1 to 65535, got 'port'"),
        ("tcp://host:70000", "the port must be a number from 1 to 65535, got '70000'"),
        ("inproc://", "is not a Dask scheduler address"),
    ],
)
def test_a_malformed_scheduler_is_a_usage_error_before_anything_runs(
    address: str, says: str, tmp_path: Path, capsys
) -> None:
    with pytest.raises(SchedulerAddressError, match=says):
        run_tasks(tiny_tasks(tmp_path / "api"), scheduler=address)
    assert main(["study", "human", "--trials", "1", "--out", str(tmp_path), "--scheduler", address]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"harps study: --scheduler {address!r}")
    assert says in err[0]
    assert list(tmp_path.iterdir()) == []


def test_without_distributed_the_scheduler_asks_for_it(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    with pytest.raises(SchedulerError, match=r"pip install 'harps\[dask\]'"):
        run_tasks(tiny_tasks(tmp_path), scheduler="tcp://127.0.0.1:8786")
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path: Path, capsys, monkeypatch) -> None:
    pytest.importorskip("distributed")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 0.5)
    argv = ["study", "human", "--trials", "1", *QUICK, "--out", str(tmp_path), "--scheduler", f"tcp://127.0.0.1:{port}"]
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == (
        f"harps study: cannot reach the Dask scheduler at tcp://127.0.0.1:{port} (tried for 0.5 s); "
        "start it (dask scheduler) or check the address"
    )


def test_a_cluster_without_workers_stops_the_study_and_a_rerun_resumes(tmp_path: Path, monkeypatch) -> None:
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(runner, "NO_WORKERS_TIMEOUT_S", 1.0)
    monkeypatch.setattr(runner, "WORKER_CHECK_S", 0.2)
    tasks = tiny_tasks(tmp_path / "dask")[:3]
    inline, _ = run_tasks(tiny_tasks(tmp_path / "inline")[:3], workers=1)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        first, failures = run_tasks(tasks[:1], scheduler=address)
        assert not failures
        assert strip(first) == strip(inline[:1])
        cluster.scale(0)  # every worker gone
        wait_for(lambda: not cluster.scheduler.workers, 10, "the worker to leave")
        with pytest.raises(SchedulerError) as stopped:
            run_tasks(tasks, scheduler=address)
        assert str(stopped.value) == (
            f"the Dask cluster at {address} has had no workers for 1 s, so the study stopped; the trials "
            "that finished (0 in this run) are kept and running the study again resumes after them"
        )
        assert read_result(tasks[0]) is not None
        assert all(read_result(t) is None for t in tasks[1:])
        assert session_files([tmp_path / "dask"]) == [tasks[0].log]
        cluster.scale(1)
        ran: list[TrialTask] = []
        resumed, failures = run_tasks(tasks, scheduler=address, on_done=lambda t, _r: ran.append(t))
    assert not failures
    assert sorted(t.log for t in ran) == sorted(t.log for t in tasks[1:])
    assert strip(resumed) == strip(inline)


def test_the_study_command_says_in_one_line_that_the_cluster_has_no_workers(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(runner, "NO_WORKERS_TIMEOUT_S", 0.5)
    monkeypatch.setattr(runner, "WORKER_CHECK_S", 0.1)
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        argv = ["study", "human", "--trials", "1", *QUICK, "--out", str(tmp_path), "--scheduler", address]
        assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == (
        f"harps study: the Dask cluster at {address} has had no workers for 0.5 s, so the study stopped; the "
        "trials that finished (0 in this run) are kept and running the study again resumes after them"
    )
