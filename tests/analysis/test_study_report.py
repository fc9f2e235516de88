"""A study's report from known results: arm rates, paired tests, the trend, the heatmap."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from harps.analysis.statistics import mcnemar_exact, wilson_interval
from harps.analysis.study_report import arm_table, trials_table, write_report
from harps.core.studies.catalogue import make_study


def result(arm: str, params: dict[str, Any], seed: int, captured: bool, ttc: float = 100.0) -> dict[str, Any]:
    return {
        "arm": arm,
        "params": params,
        "trial": seed - 1,
        "seed": seed,
        "captured": captured,
        "time_to_capture_s": ttc if captured else None,
        "duration_s": ttc if captured else 600.0,
        "decisions": 10,
        "questions": 3,
        "answers": 2,
        "statements": 1,
        "sketches": 2,
        "wall_s": 1.0,
        "file": f"{arm}/seed{seed}.mcap",
    }


def test_human_study_report_numbers(tmp_path: Path) -> None:
    study = make_study("human")
    # 10 seeds: the human arm captures 9, the robot alone 5; seeds 1-5 both, 6-9 human only, 10 neither.
    results = [result("human", {"human": "sim"}, s, s <= 9, 50.0 + s) for s in range(1, 11)]
    results += [result("none", {"human": "none"}, s, s <= 5, 200.0 + s) for s in range(1, 11)]
    report = write_report(study, results, tmp_path, "harps study human --trials 10")
    arms = {a["arm"]: a for a in report["arms"]}
    assert arms["human"]["captured"] == 9
    assert arms["human"]["capture_rate"] == pytest.approx(0.9)
    assert (arms["human"]["ci_low"], arms["human"]["ci_high"]) == pytest.approx(wilson_interval(9, 10))
    assert arms["none"]["ttc_mean_s"] == pytest.approx(203.0)
    assert arms["human"]["paper_rate"] == 0.82
    (c,) = report["comparisons"]
    assert (c["arm_only"], c["control_only"]) == (4, 0)
    assert c["p"] == pytest.approx(mcnemar_exact(4, 0))
    assert c["p_time_to_capture"] < 0.01  # 51-59 s against 201-205 s
    md = (tmp_path / "report.md").read_text()
    assert "| human | 10 | 9 | 0.90 |" in md
    assert "harps study human --trials 10" in md
    assert pd.read_csv(tmp_path / "trials.csv").shape[0] == 20


def test_sketch_count_trend_and_accuracy_heatmap(tmp_path: Path) -> None:
    counts = make_study("sketch-count")
    # The rate rises with the count, to every trial captured for the last arms (a Wilson interval ending at 1).
    results = [result(a.name, a.params, s, s <= 2 + i // 3) for i, a in enumerate(counts.arms) for s in range(1, 7)]
    report = write_report(counts, results, tmp_path / "counts", "harps study sketch-count")
    assert report["trend"]["over"] == "sketches"
    assert report["trend"]["z"] > 0
    assert (tmp_path / "counts" / "capture.png").stat().st_size > 0
    accuracy = make_study("accuracy")
    results = [result(a.name, a.params, s, (a.params.get("true") or 0.0) >= 0.7) for a in accuracy.arms for s in (1, 2)]
    report = write_report(accuracy, results, tmp_path / "acc", "harps study accuracy")
    table = arm_table(accuracy, trials_table(results))
    assert table.loc[table["arm"] == "true0.9-assumed0.3", "capture_rate"].item() == 1.0
    assert table.loc[table["arm"] == "true0.3-assumed0.9", "capture_rate"].item() == 0.0
    assert (tmp_path / "acc" / "capture.png").stat().st_size > 0
    assert report["trend"] is None


def test_baselines_are_tested_against_the_robot_alone_and_the_gap_is_reported(tmp_path: Path) -> None:
    """20 seeds: random captures 10, the heuristic 14, the robot alone 16, the clairvoyant 20
    (0.6 of the gap closed); the baselines' McNemar tests are against the robot alone."""
    study = make_study("human")
    counts = {"human": 18, "none": 16, "random": 10, "heuristic": 14, "clairvoyant": 20}
    results = [
        result(arm, {"policy": arm} if arm in ("random", "heuristic", "clairvoyant") else {}, s, s <= k)
        for arm, k in counts.items()
        for s in range(1, 21)
    ]
    report = write_report(study, results, tmp_path, "harps study human --trials 20")
    against = {c["arm"]: (c["control"], c["arm_only"], c["control_only"]) for c in report["comparisons"]}
    assert against == {
        "human": ("none", 2, 0),
        "random": ("none", 0, 6),
        "heuristic": ("none", 0, 2),
        "clairvoyant": ("none", 4, 0),
    }
    b = report["baselines"]
    assert b["alone"] == "none"
    assert b["trials"] == 20
    assert b["above_bound"] == []
    assert b["gap_closure"] == pytest.approx(0.6)
    assert b["gap_closure_ci"][0] < 0.6 < b["gap_closure_ci"][1]
    assert "closes 0.60" in (tmp_path / "report.md").read_text()
    # A "bound" that one arm beats is called out.
    beaten = [r for r in results if r["arm"] != "clairvoyant"]
    beaten += [result("clairvoyant", {"policy": "clairvoyant"}, s, s <= 17) for s in range(1, 21)]
    report = write_report(study, beaten, tmp_path / "beaten", "harps study human --trials 20")
    assert report["baselines"]["above_bound"] == ["human"]
    assert "no bound here" in (tmp_path / "beaten" / "report.md").read_text()


def test_sightings_split_the_misses_and_older_results_leave_them_unknown(tmp_path: Path) -> None:
    """8 seeds of the robot alone: 5 captured (all seen first), 2 seen and lost, 1 never seen; the
    operator's arm comes from results written before sightings were recorded."""
    study = make_study("human")
    first = {1: 10.0, 2: 20.0, 3: 30.0, 4: 40.0, 5: 50.0, 6: 60.0, 7: 70.0, 8: math.nan}  # NaN: never seen
    results = [{**result("none", {"human": "none"}, s, s <= 5), "first_sighting_s": first[s]} for s in range(1, 9)]
    results += [result("human", {"human": "sim"}, s, True) for s in range(1, 9)]
    report = write_report(study, results, tmp_path, "harps study human --trials 8")
    arms = {a["arm"]: a for a in report["arms"]}
    alone = arms["none"]
    assert (alone["sighted"], alone["lost_after_sighting"], alone["first_sighting_median_s"]) == (7, 2, 40.0)
    assert arms["human"]["sighted"] is None
    assert arms["human"]["first_sighting_median_s"] is None
    md = (tmp_path / "report.md").read_text()
    assert "| none | 8 | 5 | 0.62 | " in md
    assert "| 7 | 2 | 40 |" in md
    assert "| human | 8 | 8 | 1.00 |" in md
    assert "| - | - | - |" in md
    csv = pd.read_csv(tmp_path / "arms.csv").set_index("arm")
    assert csv.loc["none", "sighted"] == 7
    assert pd.isna(csv.loc["human", "sighted"])
    trials = pd.read_csv(tmp_path / "trials.csv")
    assert trials.loc[trials["arm"] == "none", "sighted"].tolist() == [True] * 7 + [False]
