"""Running a study's trials: in this process, on a local process pool, or on a Dask cluster.

Every trial writes its MCAP log and then, atomically, a small JSON result beside it
(``<out>/<arm>/seed<k>.mcap`` and ``.json``). A trial whose result exists is not run again, so
an interrupted study resumes where it stopped and a finished one costs nothing to re-run. The
results come back as plain dicts (arm, its parameters, the trial summary); the statistics are
:mod:`harps.analysis.studies`'s.

Determinism: a trial depends on its spec only, so the same study gives the same results on one
worker, on many, or on a cluster; only the order they finish in differs.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harps.core.mission.trial import TrialSpec, run_trial
from harps.core.studies.catalogue import EVALUATION_FIRST_SEED, Study

RESULT_SUFFIX = ".json"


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
        return json.loads(task.result_path.read_text())
    except (OSError, ValueError):
        return None


def run_task(task: TrialTask) -> dict[str, Any]:
    """Play one trial and write its result (atomically: a half-written result never counts)."""
    summary = run_trial(task.spec, task.log)
    result = {"study": task.study, "arm": task.arm, "params": task.params, "trial": task.trial, **summary}
    tmp = task.result_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result))
    os.replace(tmp, task.result_path)
    return result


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
    The pool starts its workers with "spawn", so a script that calls this with more than one
    worker needs the usual ``if __name__ == "__main__":`` guard.
    """
    done: dict[int, dict[str, Any]] = {}
    todo = []
    for i, task in enumerate(tasks):
        result = read_result(task)
        if result is None:
            todo.append(i)
        else:
            done[i] = result
    for task in tasks:
        task.log.parent.mkdir(parents=True, exist_ok=True)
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


def _on_pool(workers: int, tasks: list[TrialTask], todo: list[int]) -> Iterator[Outcome]:
    # spawn, not fork: each worker imports numba afresh and loads the cached kernels itself.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures: dict[Future, int] = {pool.submit(run_task, tasks[i]): i for i in todo}
        try:
            for future in as_completed(futures):
                i = futures[future]
                exc = future.exception()
                yield (i, future.result(), None) if exc is None else (i, None, _describe(exc))
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def _on_dask(scheduler: str, tasks: list[TrialTask], todo: list[int]) -> Iterator[Outcome]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise RuntimeError("--scheduler needs Dask's distributed package: pip install 'harps[dask]'") from None
    with Client(scheduler) as client:
        futures = {
            client.submit(run_task, tasks[i], pure=False, key=f"harps-{tasks[i].study}-{tasks[i].arm}-{i}"): i
            for i in todo
        }
        for future in dask_completed(list(futures)):
            i = futures[future]
            if future.status == "finished":
                yield i, future.result(), None
            else:
                yield i, None, _describe(future.exception())
