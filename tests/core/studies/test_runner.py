"""Studies: every definition builds, paired seeds, resume, and the same results inline, on a pool and on Dask."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from harps.core.studies.catalogue import BASELINES, GRID, STUDIES, StudySettings, make_study
from harps.core.studies.runner import read_result, run_tasks, study_tasks

TINY = StudySettings(simulations=30, particles=300, scenario="small")


def strip(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What must not depend on where or when a trial ran."""
    return [{k: v for k, v in r.items() if k not in ("wall_s", "planning_s", "file")} for r in results]


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_study_builds_with_unique_arms_and_a_control(name) -> None:
    study = make_study(name, TINY)
    names = [a.name for a in study.arms]
    assert len(names) == len(set(names)) >= 2
    assert study.control in names
    assert all("/" not in n and " " not in n for n in names)
    assert all(a.spec.session.simulations == 30 and a.spec.scenario == "small" for a in study.arms)
    assert all(a.spec.session.close_search is not None for a in study.arms)  # on by default
    assert all(a.spec.session.tie_break == "sighting" for a in study.arms)
    plain = make_study(name, StudySettings(simulations=30, close_search=False, tie_break="none"))
    assert all(a.spec.session.close_search is None and a.spec.session.tie_break == "none" for a in plain.arms)


def test_the_grids_and_the_sketch_counts_are_the_papers() -> None:
    accuracy = make_study("accuracy")
    cells = [(a.params["true"], a.params["assumed"]) for a in accuracy.arms if a.params.get("true") is not None]
    assert sorted(cells) == sorted((t, s) for t in GRID for s in GRID)
    cell = accuracy.arm("true0.3-assumed0.9")
    assert cell.spec.session.human_model.accuracy == 0.3
    assert cell.spec.assumed_accuracy == 0.9
    availability = make_study("availability").arm("true0.5-assumed0.95")
    assert availability.spec.session.human_model.availability == 0.5
    assert availability.spec.assumed_availability == 0.95
    counts = make_study("sketch-count")
    own = [a for a in counts.arms if "policy" not in a.params]
    assert [a.spec.session.human_model.max_sketches for a in own] == list(range(1, 15))
    assert make_study("human").arm("none").spec.session.human == "none"
    predictive = make_study("predictive")
    planners = {a.name: a.spec.session.planner for a in predictive.arms if "policy" not in a.params}
    assert planners == {
        "predictive": "predictive",
        "blind": "blind",
        "predictive-alone": "predictive",
        "blind-alone": "blind",
        "replan": "replan",
        "replan-alone": "replan",
    }
    assert predictive.control_of(predictive.arm("replan")) == "predictive"
    assert make_study("human").arm("human").spec.session.planner == "replan"  # the default, chosen on tuning seeds
    with pytest.raises(KeyError, match="studies: human"):
        make_study("nosuch")


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_study_carries_the_baselines_robot_alone(name: str) -> None:
    study = make_study(name)
    for policy in BASELINES:
        arm = study.arm(policy)
        assert arm.params == {"policy": policy}
        assert arm.spec.session.policy == policy
        assert arm.spec.session.human == "none"


def test_trials_share_seeds_across_arms(tmp_path: Path) -> None:
    tasks = study_tasks(make_study("modes", TINY), 3, tmp_path, first_seed=5)
    by_arm: dict[str, list[int]] = {}
    for t in tasks:
        by_arm.setdefault(t.arm, []).append(t.spec.seed)
    assert set(by_arm) == {"robot", "active", "passive", "both", *BASELINES}
    assert all(seeds == [5, 6, 7] for seeds in by_arm.values())
    assert tasks[0].log == tmp_path / "robot" / "seed5.mcap"
    assert tasks[0].result_path.suffix == ".json"


def test_a_study_resumes_where_it_stopped(tmp_path: Path) -> None:
    tasks = study_tasks(make_study("human", TINY), 2, tmp_path)
    ran: list[str] = []
    first, failures = run_tasks(tasks, workers=1, on_done=lambda t, r: ran.append(t.log.name))
    assert not failures
    assert len(first) == len(tasks) == 10
    assert len(ran) == 10
    assert all(t.log.exists() and read_result(t) is not None for t in tasks)
    ran.clear()
    again, _ = run_tasks(tasks, workers=1, on_done=lambda t, r: ran.append(t.log.name))
    assert ran == []
    assert again == first
    tasks[1].result_path.unlink()  # as if the run had been killed during that trial
    tasks[1].result_path.with_suffix(".json.tmp").write_text("{half")  # a half-written result never counts
    third, _ = run_tasks(tasks, workers=1, on_done=lambda t, r: ran.append(t.arm))
    assert ran == [tasks[1].arm]
    assert strip(third) == strip(first)


def test_a_process_pool_gives_the_same_results(tmp_path: Path) -> None:
    study = make_study("predictive", TINY)
    inline, _ = run_tasks(study_tasks(study, 2, tmp_path / "inline"), workers=1)
    pooled, failures = run_tasks(study_tasks(study, 2, tmp_path / "pool"), workers=2)
    assert not failures
    assert strip(pooled) == strip(inline)


def test_a_dask_local_cluster_runs_the_same_study(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    study = make_study("human", TINY)
    inline, _ = run_tasks(study_tasks(study, 2, tmp_path / "inline"), workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        on_dask, failures = run_tasks(study_tasks(study, 2, tmp_path / "dask"), scheduler=cluster.scheduler_address)
    assert not failures
    assert strip(on_dask) == strip(inline)
