"""The analysis notebook runs from top to bottom on freshly played trials (so it cannot rot), and the
in-process executor reports a failing cell by number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harps.analysis.notebook import NotebookError, run_notebook

NOTEBOOK = Path(__file__).resolve().parents[2] / "analysis" / "harps_analysis.ipynb"


def test_the_analysis_notebook_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HARPS_LOGS", raising=False)
    copy = tmp_path / "nb.ipynb"
    copy.write_text(NOTEBOOK.read_text())
    results = run_notebook(copy)
    printed = "".join(r["printed"] for r in results)
    assert "12 session logs" in printed
    assert "cut: True" in printed and "McNemar p =" in printed
    assert sum(r["figures"] for r in results) == 3
    rates = next(
        r["value"]
        for r in results
        if getattr(r["value"], "index", None) is not None and list(r["value"].index) == ["none", "sim"]
    )
    assert rates["trials"].tolist() == [6, 6]
    assert NOTEBOOK.read_text() == copy.read_text()  # running without --write changes nothing


def test_the_stored_notebook_shows_an_executed_run() -> None:
    notebook = json.loads(NOTEBOOK.read_text())
    code = [c for c in notebook["cells"] if c["cell_type"] == "code"]
    assert all(c["execution_count"] == i for i, c in enumerate(code, start=1))
    assert all(c["outputs"] for c in code)


def test_a_failing_cell_is_named(tmp_path: Path) -> None:
    notebook = {
        "cells": [
            {"cell_type": "markdown", "source": ["# x"]},
            {"cell_type": "code", "source": ["a = 1\n"]},
            {"cell_type": "code", "source": ["a / 0\n"]},
        ],
        "metadata": {},
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    path = tmp_path / "bad.ipynb"
    path.write_text(json.dumps(notebook))
    with pytest.raises(NotebookError, match=r"cell 2 \(code cell 2\) raised ZeroDivisionError"):
        run_notebook(path)
