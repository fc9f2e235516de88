"""analyze() and `harps analyze`: folders, broken files as rows, trials.csv, PNGs, exit codes, the JSON line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.writer import Writer

from harps.analysis.plots import plot_belief_spread, plot_trajectory
from harps.analysis.report import AnalyzeInputError, analyze, session_files
from harps.analysis.session_log import load_session
from harps.cli.analyze_command import run as run_analyze
from harps.core.mission.events import SketchAdded
from tests.support.hostile_text import FILE_TEXT, SHOWN, hostile_trial, injected
from tests.support.mcap_summary import summary_of
from tests.support.session_logs import METADATA, long_events, trial_events, write_events, write_trial

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def logs(tmp_path: Path) -> Path:
    """A study folder: a captured trial, a cut one in a subfolder, a file that is not a log."""
    root = tmp_path / "logs"
    write_trial(root / "a-trial.mcap")
    (root / "sub").mkdir()
    full = write_events(root / "sub" / "b-cut.mcap", long_events(200))
    data_end = max(c.chunk_start_offset + c.chunk_length for c in summary_of(full).chunk_indexes)
    full.write_bytes(full.read_bytes()[: int(data_end * 0.6)])  # inside the messages, not the summary
    (root / "c-broken.mcap").write_text("not a log\n")
    (root / "notes.txt").write_text("ignored: not .mcap\n")
    return root


def _args(*paths: Path | str, out: Path | None = None, json_line: bool = False) -> argparse.Namespace:
    return argparse.Namespace(paths=[str(p) for p in paths], out=None if out is None else str(out), json=json_line)


def _is_png(path: Path) -> bool:
    return path.exists() and path.stat().st_size > 1000 and path.read_bytes()[:8] == PNG_MAGIC


def test_folders_are_searched_recursively_in_order(logs: Path) -> None:
    files = session_files([logs, logs / "a-trial.mcap"])  # the file again: read once
    assert [f.name for f in files] == ["a-trial.mcap", "c-broken.mcap", "b-cut.mcap"]


def test_analyze_writes_the_table_and_plots_and_keeps_broken_files_as_rows(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    table, stats = analyze([logs], out)
    assert list(table["session"]) == ["a-trial", "c-broken", "b-cut"]
    broken = table.set_index("session").loc["c-broken"]
    assert "not an MCAP file" in broken["error"]
    assert pd.isna(broken["decisions"])
    assert table.set_index("session").loc["b-cut", "cut"]
    assert stats["n"] == 2
    assert stats["errors"] == 1
    assert stats["cut"] == 1
    assert stats["captured"] == 1
    csv = pd.read_csv(out / "trials.csv")
    assert list(csv["session"]) == ["a-trial", "c-broken", "b-cut"]
    assert "error" in csv.columns
    assert csv.loc[0, "softmax_accuracy"] == pytest.approx(4.225 / 7)
    for session in ("a-trial", "b-cut"):
        assert _is_png(out / f"{session}-trajectory.png")
        assert _is_png(out / f"{session}-belief.png")
    assert not (out / "c-broken-trajectory.png").exists()
    assert _is_png(out / "times.png")  # the Kaplan-Meier curve of the readable trials


def test_study_trials_are_named_by_arm_and_seed(tmp_path: Path) -> None:
    """A study folder names every arm's trials seed<k>: the table says which arm each came from."""
    for arm in ("human", "none"):
        write_trial(tmp_path / "study" / arm / "seed10001.mcap")
    out = tmp_path / "out"
    table, _ = analyze([tmp_path / "study"], out)
    assert sorted(table["session"]) == ["human/seed10001", "none/seed10001"]
    assert _is_png(out / "human-seed10001-trajectory.png")
    assert _is_png(out / "none-seed10001-belief.png")
    assert _is_png(out / "times.png")


def test_analyze_without_out_writes_nothing(logs: Path) -> None:
    before = sorted(p.name for p in logs.rglob("*"))
    table, _ = analyze([logs / "a-trial.mcap"])
    assert len(table) == 1
    assert sorted(p.name for p in logs.rglob("*")) == before


@pytest.mark.parametrize(
    ("given", "fragment"), [("missing.mcap", "no such file or folder"), ("empty", "no .mcap session logs")]
)
def test_usage_mistakes_raise(tmp_path: Path, given: str, fragment: str) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(AnalyzeInputError, match=fragment):
        analyze([tmp_path / given])


def test_run_analyze_exit_2_for_a_missing_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_analyze(_args(tmp_path / "nowhere")) == 2
    captured = capsys.readouterr()
    assert "no such file or folder" in captured.err
    assert str(tmp_path / "nowhere") in captured.err
    assert captured.out == ""
    assert "Traceback" not in captured.err


def test_run_analyze_exit_2_for_an_out_that_is_a_file(logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_analyze(_args(logs, out=logs / "notes.txt")) == 2
    assert "is a file" in capsys.readouterr().err


def test_run_analyze_json_alone_on_stdout_and_exit_2_for_a_file_that_is_not_a_session_log(
    logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run_analyze(_args(logs, out=out, json_line=True)) == 2  # the rest is still analysed and printed
    captured = capsys.readouterr()
    result = json.loads(captured.out)  # stdout is the one JSON object, the table is on stderr
    assert set(result) == {"trials", "summary", "modes", "out"}
    assert result["out"] == str(out)
    assert result["modes"] is None  # one mode of headless trials: no mode table
    trials = {row["session"]: row for row in result["trials"]}
    assert trials["a-trial"]["captured"] is True
    assert trials["a-trial"]["decisions"] == 2
    assert trials["a-trial"]["view_rate_per_min"] is None  # NaN becomes null
    assert trials["b-cut"]["cut"] is True
    assert trials["b-cut"]["consistent"] is None
    assert "not an MCAP file" in trials["c-broken"]["error"]
    assert result["summary"]["n"] == 2
    assert result["summary"]["errors"] == 1
    assert "c-broken.mcap" in captured.err  # the unreadable file is reported
    table_text = captured.err
    assert "a-trial" in table_text
    assert "captured at 42 s" in table_text
    assert "[cut]" in table_text


def test_run_analyze_exit_0_when_every_file_reads(logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_analyze(_args(logs / "a-trial.mcap")) == 0
    assert "a-trial" in capsys.readouterr().out


def test_plots_without_a_loadable_map(tmp_path: Path) -> None:
    meta_missing = {"scenario": str(tmp_path / "gone.toml"), "seed": "1"}
    frames = load_session(write_trial(tmp_path / "nomap.mcap", metadata=meta_missing))
    assert _is_png(plot_trajectory(frames, None, tmp_path / "t.png"))
    assert _is_png(plot_belief_spread(frames, tmp_path / "b.png"))


def test_same_names_in_two_folders_get_distinct_plots_and_odd_logs_become_error_rows(tmp_path: Path) -> None:
    write_trial(tmp_path / "x" / "run.mcap")
    write_trial(tmp_path / "y" / "run.mcap")
    odd = tmp_path / "y" / "odd.mcap"
    with open(odd, "wb") as f:  # an MCAP file whose /harps/answer channel has no schema: not HARPS's
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/harps/answer", "json", 0)
        writer.add_metadata("harps.session", {"scenario": "default"})
        writer.add_message(channel, 1, json.dumps({"t": 1.0, "reply": "yes"}).encode(), 1)
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish is unannotated
    out = tmp_path / "out"
    table, stats = analyze([tmp_path / "x", tmp_path / "y"], out)
    assert list(table["session"]) == ["run", "odd", "run"]
    assert "not a session log HARPS wrote" in table.loc[1, "error"]
    assert stats["errors"] == 1
    assert stats["n"] == 2
    assert _is_png(out / "run-trajectory.png")
    assert _is_png(out / "run-2-trajectory.png")


def test_plots_show_odd_labels_literally_without_warnings(tmp_path: Path) -> None:
    """A sketch called with mathtext, an emoji and CJK draws as text (no ParseFatalException, no glyph warning)."""
    import warnings

    from harps.analysis.plots import literal

    assert literal(r"$\foo{$ Teich 池 🙂") == r"\$\foo{\$ Teich ? ?"
    frames = load_session(write_trial(tmp_path / "odd.mcap"))
    sketches = frames["harps/sketch"].copy()
    sketches["label"] = [r"$\foo{$", "池塘 🙂"][: len(sketches)]
    frames["harps/sketch"] = sketches
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a missing glyph would warn
        assert _is_png(plot_trajectory(frames, None, tmp_path / "odd.png"))


def test_harps_analyze_prints_hostile_log_text_as_text(tmp_path: Path) -> None:
    """Escapes in the file name, mode, planner and scenario are shown, not obeyed; markup in the
    output folder's name is shown as typed, and the JSON line still comes last."""
    logs = tmp_path / "logs"
    hostile_trial(logs / f"odd{FILE_TEXT}.mcap")
    out = tmp_path / "out[/]x[bold]"
    run = subprocess.run(
        [sys.executable, "-m", "harps", "analyze", str(logs), "--out", str(out), "--json"],
        capture_output=True,
        env={**os.environ, "COLUMNS": "400"},  # no line of the table wraps
        timeout=120,
    )
    assert run.returncode == 0, run.stderr.decode()
    assert injected(run.stdout + run.stderr) == []
    text = run.stderr.decode()  # --json: the table on stderr, stdout the one JSON object
    assert f"odd{SHOWN}" in text
    assert f"both{SHOWN}" in text
    assert "[bold]B[_]" in text
    assert f"wrote {out / 'trials.csv'} and the plots" in text
    assert json.loads(run.stdout)["out"] == str(out)
    assert (out / "trials.csv").exists()
    assert _is_png(out / f"odd{FILE_TEXT}-trajectory.png")


def test_mathtext_in_a_label_a_file_name_and_a_scenario_name_is_drawn_literally(tmp_path: Path) -> None:
    """``$\\foo{$`` would stop matplotlib's mathtext parser; every plot and trials.csv are still written."""
    math = r"$\foo{$"
    events = [
        dataclasses.replace(e, label=math) if isinstance(e, SketchAdded) and e.label == "Pond" else e
        for e in trial_events()
    ]
    logs = tmp_path / "logs"
    write_events(logs / f"{math}.mcap", events, {**METADATA, "scenario": math})  # no such map: the title says so
    out = tmp_path / "out"
    assert run_analyze(_args(logs, out=out)) == 0
    assert list(pd.read_csv(out / "trials.csv")["session"]) == [math]
    assert _is_png(out / f"{math}-trajectory.png")
    assert _is_png(out / f"{math}-belief.png")


def test_a_path_is_coloured_by_time_with_its_direction_and_ends_in_the_legend() -> None:
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.text import Annotation

    from harps.analysis.plots import ARROW_EVERY_S, _timed_path

    t = np.arange(0.0, 121.0)
    track = pd.DataFrame({"x": 5.0 * t, "y": 100.0 + 0 * t}, index=pd.Index(t, name="t"))
    ax = Figure().add_subplot()
    lines = _timed_path(ax, track, "x", "y", "-", "drone", Normalize(0.0, 120.0))
    assert lines is not None
    colours = lines.get_array()
    assert colours is not None
    assert np.array_equal(colours, t[:-1])
    arrows = [a for a in ax.texts if isinstance(a, Annotation) and a.arrow_patch is not None]
    assert len(arrows) == len(np.arange(ARROW_EVERY_S / 2, 120.0, ARROW_EVERY_S))  # pointing east, the way it went
    assert all(a.xy[0] > a.xyann[0] for a in arrows)
    assert {"drone", "drone: start", "drone: end"} <= set(ax.get_legend_handles_labels()[1])
