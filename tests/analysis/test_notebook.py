"""The example notebook runs under the standard tools (nbclient with an IPython kernel), figures
included, reproduces the outputs stored in it, and takes its log folder from its parameters cell."""

from __future__ import annotations

import base64
import copy
import os
import re
from pathlib import Path
from typing import Any
from unittest import mock

import nbformat
import pytest
from nbclient import NotebookClient

from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, run_trial
from tests.support.paths import REPOSITORY

NOTEBOOK = REPOSITORY / "examples" / "harps_analysis.ipynb"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


NUMBER = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?")


def _execute(notebook: Any, folder: Path) -> Any:
    ran = copy.deepcopy(notebook)
    # the environment's own python3 kernel, not one a user installed in their home folder
    with mock.patch.dict(os.environ, {"JUPYTER_PREFER_ENV_PATH": "1"}):
        NotebookClient(ran, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(folder)}}).execute()
    return ran


def _parameters_index(notebook: Any) -> int:
    return next(i for i, c in enumerate(notebook.cells) if "parameters" in c.metadata.get("tags", []))


def _rounded(text: str | None) -> str | None:
    """``text`` with every decimal number to 6 significant digits: floating point from another
    numpy or CPU may differ in the last digits, the figures may not."""
    return None if text is None else NUMBER.sub(lambda m: f"{float(m.group()):.6g}", text)


def _texts(cell: Any) -> list[Any]:
    """A code cell's outputs without its images (compared separately: they are checked to be PNGs).

    Consecutive stream outputs of one stream are joined, as a notebook shows them: the kernel
    sends a print in one message or in several, by when its output thread flushes.
    """
    outputs: list[Any] = []
    for output in cell.outputs:
        previous = outputs[-1] if outputs else None
        if output.output_type == "stream" and previous and previous[0] == "stream" and previous[1] == output.name:
            outputs[-1] = ("stream", output.name, previous[2] + output.text, {})
        else:
            data = {k: v for k, v in output.get("data", {}).items() if k != "image/png"}
            outputs.append((output.output_type, output.get("name"), output.get("text"), data))
    return [
        (kind, name, _rounded(text), {k: _rounded(v) for k, v in shown.items()}) for kind, name, text, shown in outputs
    ]


def _images(cell: Any) -> list[bytes]:
    return [base64.b64decode(o.data["image/png"]) for o in cell.outputs if "image/png" in o.get("data", {})]


@pytest.fixture(scope="module")
def stored() -> Any:
    notebook = nbformat.read(NOTEBOOK, as_version=4)  # type: ignore[no-untyped-call]  # nbformat is unannotated
    nbformat.validate(notebook)  # nbformat 4.5: every cell has an id
    return notebook


def test_the_stored_notebook_is_valid_and_shows_an_executed_run(stored: Any) -> None:
    assert (stored.nbformat, stored.nbformat_minor) >= (4, 5)
    assert len({c.id for c in stored.cells}) == len(stored.cells)
    code = [c for c in stored.cells if c.cell_type == "code"]
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))
    assert all(c.outputs for c in code[1:])  # all but the parameters cell show something
    assert sum(len(_images(c)) for c in code) == 4  # three drawn in the notebook, one by harps.analysis.plots
    assert "matplotlib.use(" not in "".join(c.source for c in code)  # inline figures stay on
    assert stored.cells[_parameters_index(stored)].source.startswith("logs_dir = None")


def test_the_notebook_runs_under_nbclient_and_reproduces_its_stored_outputs(stored: Any, tmp_path: Path) -> None:
    ran = _execute(stored, tmp_path)
    code = [(a, b) for a, b in zip(stored.cells, ran.cells, strict=True) if a.cell_type == "code"]
    for before, after in code:
        assert _texts(after) == _texts(before), before.source.splitlines()[0]
        assert len(_images(after)) == len(_images(before))
        assert all(png.startswith(PNG_SIGNATURE) and len(png) > 5000 for png in _images(after))
    printed = "".join(o.get("text", "") for _, cell in code for o in cell.outputs)
    assert "12 session logs" in printed
    assert "McNemar p =" in printed
    assert "cut: True; " in printed
    assert re.search(r"to t = (399|400) s of 600 s", printed)


def test_the_parameters_cell_points_the_notebook_at_a_folder(stored: Any, tmp_path: Path) -> None:
    """As papermill does: a cell after the parameters cell sets ``logs_dir``."""
    logs = tmp_path / "my logs"
    for human in ("sim", "none"):
        spec = TrialSpec(seed=2, session=SessionConfig(human=human).with_budget(simulations=100, particles=1000))
        run_trial(spec, logs / "nested" / f"{human}.mcap")
    notebook = copy.deepcopy(stored)
    injected = nbformat.v4.new_code_cell(  # type: ignore[no-untyped-call]  # nbformat is unannotated
        f"logs_dir = {str(logs)!r}", metadata={"tags": ["injected-parameters"]}
    )
    notebook.cells.insert(_parameters_index(notebook) + 1, injected)
    ran = _execute(notebook, tmp_path)
    printed = "".join(o.get("text", "") for c in ran.cells if c.cell_type == "code" for o in c.outputs)
    assert "2 session logs in my logs" in printed
    assert "'n': 2" in printed
