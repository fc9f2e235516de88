"""Running a study's trials: in this process, on a local process pool, or on a Dask cluster.

Every trial writes its MCAP log under a temporary name of its own (``seed<k>.mcap.<tag>.part``),
renames it into place once the trial has finished, and then, atomically, writes a small JSON
result beside it (``<out>/<arm>/seed<k>.mcap`` and ``.json``). So a log under its final name is
always complete, and a trial whose result exists is not run again: an interrupted study resumes
where it stopped and a finished one costs nothing to re-run. The temporary files of a trial that
was killed are removed by the next run. The results come back as plain dicts (arm, its
parameters, the trial summary); the statistics are :mod:`harps.analysis.study_report`'s.

One run at a time per study folder: :func:`run_tasks` holds an exclusive lock on
``<out>/.lock`` (:func:`study_lock`) and refuses with :class:`StudyBusyError` while another run
holds it. Pool workers end with the process that started them, even when it is killed. On Dask,
a scheduler that cannot be reached, or a cluster left without workers for
:data:`NO_WORKERS_TIMEOUT_S`, stops the run with a :class:`SchedulerError`; the finished trials
are kept for the next run to resume.

Determinism: a trial depends on its spec only, so the same study gives the same results on one
worker, on many, or on a cluster; only the order they finish in differs.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import multiprocessing
import os
import re
import secrets
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from harps.core.errors import HarpsError
from harps.core.mission.trial import TrialSpec, run_trial
from harps.core.studies.catalogue import EVALUATION_FIRST_SEED, UNRECORDED, Study, StudySettings

if sys.platform != "win32":
    import fcntl

RESULT_SUFFIX = ".json"
LOCK_NAME = ".lock"
"""The lock file in the study folder; it holds the pid of the run that has the folder."""
SETTINGS_NAME = "settings.json"
"""The settings a study folder's trials are played with (see :func:`claim_settings`)."""
PART_SUFFIX = ".part"
"""Ends the temporary name of a log being written."""
TMP_SUFFIX = ".tmp"
"""Ends the temporary name of a result being written."""
PARENT_POLL_S = 0.5
"""How often a pool worker checks that the process that started it is still there."""
CONNECT_TIMEOUT_S = 10.0
"""How long to try reaching a Dask scheduler before giving up."""
NO_WORKERS_TIMEOUT_S = 60.0
"""How long a Dask cluster may have no workers before the run stops instead of waiting."""
WORKER_CHECK_S = 1.0
"""How often, while waiting for trials, the Dask cluster's workers are counted."""
DASK_POLL_S = 0.2
"""How long to sleep between looks for finished Dask trials."""
DASK_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss")
"""Dask protocols addressed as ``scheme://host:port``; ``inproc://`` addresses are taken as they are."""

_NETWORK_ADDRESS = re.compile(r"(?P<scheme>[a-z]+)://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[^:/]*)")
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
_T = TypeVar("_T")


class StudyBusyError(HarpsError):
    """Another run holds the study folder: two runs at once would overwrite each other's trials."""

    def __init__(self, folder: Path, pid: int | None) -> None:
        self.folder = folder
        self.pid = pid
        super().__init__(
            f"{self.holder} is running in {folder}; wait for it to finish or give the study another folder"
        )

    @property
    def holder(self) -> str:
        """Who holds the folder, in words: ``another harps study (pid 1234)``."""
        return "another harps study" + (f" (pid {self.pid})" if self.pid is not None else "")


class StudySettingsError(HarpsError):
    """A study folder whose trials were played with other settings than this run's: resuming
    would mix trials of two settings under one report."""


def _holds_results(folder: Path) -> bool:
    return any(folder.glob(f"*/*{RESULT_SUFFIX}"))


def claim_settings(folder: Path, settings: StudySettings) -> str | None:
    """Record ``settings`` in ``folder``, or check them against the record of its trials.

    The record binds once the folder holds a finished trial: before that (a run that failed or was
    stopped before any trial finished) it is replaced. Raises :class:`StudySettingsError` when the
    folder's trials were played with other settings, or its record cannot be read. A folder whose
    trials predate the record is taken as played with this run's settings, except those recorded
    since (:data:`UNRECORDED`), which must be what it was played with; the returned warning says so
    (else None).
    """
    wanted = settings.played()
    path = folder / SETTINGS_NAME
    folder.mkdir(parents=True, exist_ok=True)
    try:
        recorded = json.loads(path.read_text())
    except FileNotFoundError:
        if _holds_results(folder):  # trials from before the record: played without the later settings
            differences = _differences(wanted | UNRECORDED, wanted)
            if differences:
                raise StudySettingsError(
                    f"{folder} holds trials from before studies recorded their settings, played with"
                    f" {', '.join(differences)}; resuming would mix the two in one report: give a fresh --out,"
                    " or those settings"
                ) from None
        if not _record(path, wanted):  # another host recorded first: theirs holds
            return claim_settings(folder, settings)
        if not _holds_results(folder):
            return None
        return (
            f"{folder} holds trials from before studies recorded their settings: they are taken as played"
            f" with this run's ({', '.join(f'{k} {v!r}' for k, v in wanted.items())})"
        )
    except (OSError, ValueError) as exc:
        if _holds_results(folder):
            raise StudySettingsError(
                f"cannot read {path} ({exc.__class__.__name__}); remove it only if every trial in {folder} was"
                " played with this run's settings"
            ) from None
        _record(path, wanted, replace=True)
        return None
    if not isinstance(recorded, dict):
        recorded = {}
    defaults = StudySettings().played() | UNRECORDED  # a setting added since the record was written
    differences = _differences(defaults | recorded, wanted)
    if not differences:
        return None
    if not _holds_results(folder):
        _record(path, wanted, replace=True)
        return None
    raise StudySettingsError(
        f"{folder} holds trials played with {', '.join(differences)}; resuming would mix the two in one"
        " report: give a fresh --out, or this folder's settings"
    )


def _differences(played: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """Each setting of ``wanted`` that ``played`` (what a folder's trials were played with, every
    key of ``wanted`` in it) has otherwise, as "key played (this run: wanted)"."""
    return [f"{key} {played[key]!r} (this run: {value!r})" for key, value in wanted.items() if played[key] != value]


def _record(path: Path, settings: dict[str, Any], replace: bool = False) -> bool:
    """Write the settings record; without ``replace`` only if none exists (False when one did: two
    hosts sharing a folder without working locks cannot both record)."""
    tmp = _temporary(path, TMP_SUFFIX)
    try:
        tmp.write_text(json.dumps(settings, indent=1) + "\n")
        if replace:
            os.replace(tmp, path)
            return True
        try:
            os.link(tmp, path)
        except FileExistsError:
            return False
        except OSError:  # a file system without hard links: no exclusive create, the lock must do
            os.replace(tmp, path)
        return True
    finally:
        tmp.unlink(missing_ok=True)


class SchedulerError(HarpsError):
    """The Dask cluster cannot run the study: not installed, not reachable, or without workers."""


class SchedulerAddressError(SchedulerError):
    """A scheduler address that is not a Dask address."""


@dataclass(frozen=True)
class TrialTask:
    """One trial of one arm, with where it goes."""

    study: str
    arm: str
    params: dict[str, Any]
    trial: int
    """Index within the arm, from 0."""
    spec: TrialSpec
    log: Path
    """The MCAP file."""

    @property
    def result_path(self) -> Path:
        """The JSON result written when the trial is done."""
        return self.log.with_suffix(RESULT_SUFFIX)


@dataclass(frozen=True)
class TrialFailure:
    """A trial that raised: which one, and the traceback."""

    task: TrialTask
    error: str


def study_tasks(study: Study, trials: int, out_dir: Path, first_seed: int = EVALUATION_FIRST_SEED) -> list[TrialTask]:
    """Every trial of the study, arm by arm; trial i of every arm has seed ``first_seed + i``."""
    tasks = []
    for arm in study.arms:
        for i in range(trials):
            seed = first_seed + i
            spec = dataclasses.replace(arm.spec, seed=seed)
            tasks.append(
                TrialTask(study.name, arm.name, dict(arm.params), i, spec, out_dir / arm.name / f"seed{seed}.mcap")
            )
    return tasks


def read_result(task: TrialTask) -> dict[str, Any] | None:
    """The finished trial's result, or None when it has not run (or its result is unreadable)."""
    try:
        result: dict[str, Any] = json.loads(task.result_path.read_text())
        return result
    except (OSError, ValueError):
        return None


def _temporary(final: Path, suffix: str) -> Path:
    # pid and a random part: unique between processes, threads and the hosts of a shared folder
    return final.with_name(f"{final.name}.{os.getpid()}-{secrets.token_hex(4)}{suffix}")


def _into_place(final: Path, suffix: str, write: Callable[[Path], _T]) -> _T:
    """``write`` a file under a temporary name of its own, then rename it to ``final``; a write
    that fails or is interrupted leaves no file behind under either name."""
    tmp = _temporary(final, suffix)
    try:
        out = write(tmp)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def run_task(task: TrialTask) -> dict[str, Any]:
    """Play one trial, then move its log into place and write its result.

    The log is written under a temporary name and renamed only once the trial has finished, and
    the result goes the same way after it, so a killed trial leaves neither a cut log under the
    final name nor a result.
    """
    summary = _into_place(task.log, PART_SUFFIX, lambda part: run_trial(task.spec, part))
    result = {
        "study": task.study,
        "arm": task.arm,
        "params": task.params,
        "trial": task.trial,
        **summary.to_json(),
        "file": str(task.log),
    }
    _into_place(task.result_path, TMP_SUFFIX, lambda tmp: tmp.write_text(json.dumps(result)))
    return result


def _remove_leftovers(tasks: list[TrialTask]) -> None:
    """Delete the temporary files killed trials left (only with the study folder locked)."""
    finals: dict[Path, set[str]] = {}
    for task in tasks:
        finals.setdefault(task.log.parent, set()).update((task.log.name, task.result_path.name))
    for folder, names in finals.items():
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for entry in entries:
            for suffix in (PART_SUFFIX, TMP_SUFFIX):
                if not entry.name.endswith(suffix):
                    continue
                stem = entry.name[: -len(suffix)]
                # "<final>.<tag>.part", "<final>.<tag>.tmp", or a bare "<final>.tmp"
                if stem in names or stem.rpartition(".")[0] in names:
                    Path(entry.path).unlink(missing_ok=True)


@dataclass
class _Held:
    fd: int
    thread: int
    depth: int
    exclusive: bool


_held: dict[Path, _Held] = {}
_held_guard = threading.Lock()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 64, 0).decode(errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _try_lock(fd: int) -> bool | None:
    """Take the exclusive lock without waiting: True when taken, False when another open file
    holds it, None when this system or file system has no such locks."""
    if sys.platform == "win32":
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:  # e.g. a network mount without lock support
        return None
    return True


@contextmanager
def study_lock(folder: Path) -> Iterator[bool]:
    """Hold ``folder`` (a study's output) for one run; :class:`StudyBusyError` at once if another has it.

    The lock is ``folder/.lock``, an advisory lock the system drops when its holder ends however
    it ends, so a killed run never leaves the folder locked. The same thread may take it again
    (``harps study`` holds it around :func:`run_tasks`, which takes it too); another thread or
    process is refused. Yields whether the folder is really held: False where the file system
    has no locks, and the run goes on unlocked rather than not at all (each trial's own files
    are still written under names no other run uses).
    """
    folder.mkdir(parents=True, exist_ok=True)
    key = folder.resolve()
    me = threading.get_ident()
    with _held_guard:
        held = _held.get(key)
        if held is not None and held.thread == me:
            held.depth += 1
        else:
            fd = os.open(key / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                locked = _try_lock(fd)
                if locked is False:
                    raise StudyBusyError(folder, _read_pid(fd))
                if locked:  # the pid is only for the refusal message of the next run
                    os.ftruncate(fd, 0)
                    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            except BaseException:
                os.close(fd)
                raise
            held = _held[key] = _Held(fd, me, 1, exclusive=bool(locked))
    try:
        yield held.exclusive
    finally:
        with _held_guard:
            held.depth -= 1
            if held.depth == 0:
                del _held[key]
                os.close(held.fd)  # closing the file releases the lock


def check_scheduler(address: str) -> str:
    """``address`` if it is a Dask scheduler address (``tcp://host:port``, ...), else :class:`SchedulerAddressError`."""
    schemes = ", ".join(DASK_SCHEMES[:-1]) + f" or {DASK_SCHEMES[-1]}"
    expected = f"give it as scheme://host:port with scheme {schemes} (e.g. tcp://10.0.0.5:8786), or inproc://..."
    if address.startswith("inproc://") and len(address) > len("inproc://"):
        return address
    match = _NETWORK_ADDRESS.fullmatch(address)
    if match is None or match["scheme"] not in DASK_SCHEMES:
        raise SchedulerAddressError(f"{address!r} is not a Dask scheduler address; {expected}")
    port = match["port"]
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise SchedulerAddressError(f"{address!r}: the port must be a number from 1 to 65535, got {port!r}")
    return address


def _describe(exc: BaseException) -> str:
    return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).strip()


def run_tasks(
    tasks: list[TrialTask],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[TrialTask, dict[str, Any] | None], None] | None = None,
) -> tuple[list[dict[str, Any]], list[TrialFailure]]:
    """Run the tasks that have no result yet; (every result, in task order; the failures).

    ``workers`` = 1 runs in this process; more use a process pool (default: one per core).
    ``scheduler`` (``tcp://host:port``) sends the trials to a Dask cluster instead.
    ``on_done(task, result)`` is called as each trial finishes (result None when it failed).
    The study folders (each log's grandparent, ``<out>`` of :func:`study_tasks`) are locked for
    the run (:class:`StudyBusyError` when another run has one); :class:`SchedulerError` for a
    cluster that cannot run the study.
    The pool starts its workers with "spawn", so a script that calls this with more than one
    worker needs the usual ``if __name__ == "__main__":`` guard.
    """
    if scheduler is not None:
        check_scheduler(scheduler)
        _dask()
    with _locked(sorted({task.log.parent.parent for task in tasks})) as exclusive:
        return _run_locked(tasks, workers, scheduler, on_done, tidy=exclusive)


@contextmanager
def _locked(folders: list[Path]) -> Iterator[bool]:
    """Every folder held; whether each is held exclusively."""
    if not folders:
        yield True
        return
    with study_lock(folders[0]) as first, _locked(folders[1:]) as rest:
        yield first and rest


def _run_locked(
    tasks: list[TrialTask],
    workers: int | None,
    scheduler: str | None,
    on_done: Callable[[TrialTask, dict[str, Any] | None], None] | None,
    *,
    tidy: bool,
) -> tuple[list[dict[str, Any]], list[TrialFailure]]:
    for task in tasks:
        task.log.parent.mkdir(parents=True, exist_ok=True)
    if tidy:  # unlocked, the temporary files may be another live run's
        _remove_leftovers(tasks)
    done: dict[int, dict[str, Any]] = {}
    todo = []
    for i, task in enumerate(tasks):
        result = read_result(task)
        if result is None:
            todo.append(i)
        else:
            done[i] = result
    failures: list[TrialFailure] = []
    if scheduler is not None:
        outcomes = _on_dask(scheduler, tasks, todo)
    elif (workers or os.cpu_count() or 1) <= 1 or len(todo) <= 1:
        outcomes = _inline(tasks, todo)
    else:
        outcomes = _on_pool(workers or os.cpu_count() or 1, tasks, todo)
    for i, result, error in outcomes:
        if error is None:
            done[i] = result
        else:
            failures.append(TrialFailure(tasks[i], error))
        if on_done is not None:
            on_done(tasks[i], result)
    return [done[i] for i in sorted(done)], failures


Outcome = tuple[int, Any, str | None]


def _inline(tasks: list[TrialTask], todo: list[int]) -> Iterator[Outcome]:
    for i in todo:
        try:
            yield i, run_task(tasks[i]), None
        except Exception as exc:
            yield i, None, _describe(exc)


def _die_with_parent(parent: int) -> None:
    """Pool-worker initializer: end this worker as soon as ``parent`` (the process that started it) is gone.

    Without it a killed ``harps study`` leaves its workers running trials for nobody. On Linux
    the kernel kills the worker when its parent ends; everywhere a watcher thread notices the
    parent's pid change (the worker is re-parented) and exits.
    """
    if sys.platform == "linux":
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watcher below still ends the worker, only a little later
    if os.getppid() != parent:  # the parent died before the death signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="harps-parent-watch", daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)  # no clean-up: nobody is waiting for this worker's trial any more


def _on_pool(workers: int, tasks: list[TrialTask], todo: list[int]) -> Iterator[Outcome]:
    # spawn, not fork: each worker imports numba afresh and loads the cached kernels itself.
    # Linux's death signal follows the thread that started a worker; submit() starts them all
    # from this thread, which outlives the pool.
    with ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_die_with_parent,
        initargs=(os.getpid(),),
    ) as pool:
        futures: dict[Future[dict[str, Any]], int] = {pool.submit(run_task, tasks[i]): i for i in todo}
        try:
            for future in as_completed(futures):
                i = futures[future]
                exc = future.exception()
                yield (i, future.result(), None) if exc is None else (i, None, _describe(exc))
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def _dask() -> Any:
    """Dask's ``distributed`` module, or :class:`SchedulerError` saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise SchedulerError("--scheduler needs Dask's distributed package: pip install 'harps[dask]'") from None
    return distributed


class _WorkerWatch:
    """Counts the cluster's workers now and then; raises once it has had none for too long."""

    def __init__(self, client: Any, address: str) -> None:
        self._client = client
        self._address = address
        self._checked = -float("inf")
        self._none_since: float | None = None

    def check(self, finished: int) -> None:
        """Count the workers if it is time to; :class:`SchedulerError` when there were none for too long."""
        now = time.monotonic()
        if now - self._checked < WORKER_CHECK_S:
            return
        self._checked = now
        try:
            workers = len(self._client.nthreads())
        except OSError:  # the scheduler itself is gone: no workers either
            workers = 0
        if workers:
            self._none_since = None
            return
        if self._none_since is None:
            self._none_since = now
        elif now - self._none_since >= NO_WORKERS_TIMEOUT_S:
            raise _stopped(
                f"the Dask cluster at {self._address} has had no workers for {NO_WORKERS_TIMEOUT_S:g} s", finished
            )


def _stopped(why: str, finished: int) -> SchedulerError:
    return SchedulerError(
        f"{why}, so the study stopped; the trials that finished ({finished} in this run) are kept "
        "and running the study again resumes after them"
    )


def _on_dask(scheduler: str, tasks: list[TrialTask], todo: list[int]) -> Iterator[Outcome]:
    distributed = _dask()
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError):
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {scheduler} (tried for {CONNECT_TIMEOUT_S:g} s); "
            "start it (dask scheduler) or check the address"
        ) from None
    with client:
        futures = {
            client.submit(run_task, tasks[i], pure=False, key=f"harps-{tasks[i].study}-{tasks[i].arm}-{i}"): i
            for i in todo
        }
        pending = distributed.as_completed(list(futures))
        watch = _WorkerWatch(client, scheduler)
        finished = 0
        # Polled rather than blocking, so that a cluster whose workers all died is noticed.
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            for future in batch:
                if future.status == "cancelled":  # never by this run: the scheduler dropped its trials
                    raise _stopped(f"the Dask scheduler at {scheduler} dropped the study's trials", finished)
                outcome = _dask_outcome(futures[future], future)
                finished += outcome[2] is None
                yield outcome
            if not batch:
                watch.check(finished)
                time.sleep(DASK_POLL_S)


def _dask_outcome(i: int, future: Any) -> Outcome:
    if future.status == "finished":
        return i, future.result(), None
    return i, None, _describe(future.exception())
