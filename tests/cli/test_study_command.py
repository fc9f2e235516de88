"""`harps study`: a quick study end to end, its report, resume, and bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.core.provenance import describe_software, software_versions

QUICK = ["--trials", "2", "--sims", "30", "--particles", "300", "--workers", "1"]


def last_json(text: str) -> dict[str, Any]:
    result: dict[str, Any] = json.loads(text)  # --json: stdout is the one JSON object, nothing else
    return result


@pytest.mark.parametrize("name", ["human", "sketch-rate"])
def test_a_quick_study_runs_end_to_end_and_resumes(name: str, tmp_path: Path, capsys) -> None:
    argv = ["study", name, *QUICK, "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    report = last_json(capsys.readouterr().out)
    arms = report["arms"]
    assert report["ran"] == 2 * len(arms)
    assert report["resumed"] == 0
    assert report["failed"] == 0
    assert all(a["trials"] == 2 and 0 <= a["captured"] <= 2 for a in arms)
    folder = tmp_path / name
    for file in ("trials.csv", "arms.csv", "report.md", "capture.png", "times.png", "belief.png"):
        assert (folder / file).stat().st_size > 0, file
    md = (folder / "report.md").read_text()
    assert f"harps study {name}" in md
    assert "| arm | trials |" in md
    assert f"Report written by: {describe_software(software_versions())}" in md
    assert report["software"] == software_versions()
    assert len(report["comparisons"]) == len(arms) - 1
    assert main(argv) == 0  # the second time every trial is resumed, and the figures are the same
    again = last_json(capsys.readouterr().out)
    assert again["ran"] == 0
    assert again["resumed"] == 2 * len(arms)
    assert again["arms"] == arms


def test_resuming_with_other_settings_is_refused_and_touches_nothing(tmp_path: Path, capsys) -> None:
    """The folder records its settings; a run with others exits 2 saying which, and adds no
    trial; a damaged record is refused too; a folder from before the record is taken as it is."""
    quick = ["study", "human", "--trials", "1", "--particles", "300", "--workers", "1", "--out", str(tmp_path)]
    assert main([*quick, "--sims", "30"]) == 0
    folder = tmp_path / "human"
    assert json.loads((folder / "settings.json").read_text())["simulations"] == 30
    results = sorted(folder.glob("*/*.json"))
    report = (folder / "report.md").read_text()
    capsys.readouterr()
    for other, said in (
        (["--sims", "40"], "simulations 30 (this run: 40)"),
        (["--sims", "30", "--no-close-search"], "close_search True (this run: False)"),
        (["--sims", "30", "--tie-break", "none"], "tie_break 'sighting' (this run: 'none')"),
    ):
        assert main([*quick, *other]) == EXIT_USAGE
        err = " ".join(capsys.readouterr().err.split())  # the message may wrap
        assert said in err
        assert "fresh --out" in err
        assert "Traceback" not in err
    assert sorted(folder.glob("*/*.json")) == results
    assert (folder / "report.md").read_text() == report
    (folder / "settings.json").write_text("{not json")
    assert main([*quick, "--sims", "30"]) == EXIT_USAGE
    assert "cannot read" in capsys.readouterr().err
    (folder / "settings.json").unlink()  # a folder written before settings were recorded (no tie-break then)
    assert main([*quick, "--sims", "30"]) == EXIT_USAGE
    assert "tie_break 'none' (this run: 'sighting')" in " ".join(capsys.readouterr().err.split())
    assert main([*quick, "--sims", "30", "--tie-break", "none"]) == 0
    assert json.loads((folder / "settings.json").read_text())["simulations"] == 30


def test_unknown_study_exits_2_listing_the_studies(capsys) -> None:
    assert main(["study", "chess"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "no study called 'chess'" in err
    assert "sketch-count" in err
    assert "Traceback" not in err


async def test_a_study_trial_replays_and_the_folder_analyses(tmp_path: Path, capsys) -> None:
    from harps.replay.app import create_replay

    assert (
        main(
            [
                "study",
                "modes",
                "--trials",
                "1",
                "--sims",
                "30",
                "--particles",
                "300",
                "--workers",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    capsys.readouterr()
    logs = sorted((tmp_path / "modes").rglob("*.mcap"))
    assert len(logs) == 7  # one trial per mode, and one per baseline
    app = create_replay(logs[0], clock="manual")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.press("end")
        assert app.t == app.recording.duration > 0
        assert app.recording.moments[-1].kind in ("capture", "end")
    assert main(["analyze", str(tmp_path / "modes"), "--json"]) == 0
    line = last_json(capsys.readouterr().out)
    # simulated operators get their own columns; they never pool with console sessions
    assert [row["mode"] for row in line["modes"]] == [
        "active (sim)", "passive (sim)", "both (sim)", "robot",
        "clairvoyant (baseline)", "heuristic (baseline)", "random (baseline)",
    ]  # fmt: skip


def test_a_control_that_always_or_never_captured_gives_no_nan(tmp_path: Path, capsys) -> None:
    """One trial per arm: every control's rate is 0 or 1, where the binomial test is undefined."""

    def strict(constant: str) -> None:
        raise AssertionError(f"{constant} in the JSON report")

    quick = ["--trials", "1", "--sims", "30", "--particles", "300", "--workers", "1", "--out", str(tmp_path)]
    assert main(["study", "human", *quick, "--json"]) == 0
    report = json.loads(capsys.readouterr().out, parse_constant=strict)
    assert all(c["p_binomial"] is None for c in report["comparisons"])
    assert main(["study", "human", *quick]) == 0
    out = " ".join(capsys.readouterr().out.split())  # the table wraps at the terminal's width
    assert not re.search(r"\bnan\b", out)
    assert "no binomial test (the control's rate is 0 or 1)" in out
    assert "random and clairvoyant captured at the same rate: no gap to close" in out


def test_markup_in_the_output_folder_is_shown_as_typed(tmp_path: Path, capsys, monkeypatch) -> None:
    """``[/]`` would end a markup tag that was never opened, and ``[bold]`` would vanish."""
    monkeypatch.setenv("COLUMNS", "400")  # no line wraps
    out = tmp_path / "st[/]o[bold]"
    quick = ["--trials", "1", "--sims", "30", "--particles", "300", "--workers", "1"]
    assert main(["study", "human", *quick, "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    where = out / "human"
    assert last_json(captured.out)["out"] == str(where)
    assert (where / "report.md").exists()
    assert f"(0 already done) into {where}" in captured.err
    assert f"report: {where / 'report.md'}" in captured.err  # --json: the lines on stderr
