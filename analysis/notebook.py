"""Execute a Jupyter notebook in this process, the way the test suite keeps ``analysis/*.ipynb`` honest.

``python -m harps.analysis.notebook NOTEBOOK.ipynb [--write]`` runs the code cells in order in one
namespace (like a kernel would), fails on the first error with the cell's number, and with
``--write`` stores each cell's printed output, the value of its last expression and its
matplotlib figures (PNG) back into the notebook, so the file on disk shows an executed run.
No Jupyter server or kernel is needed (nbclient would add a dozen packages for the same
result); the notebook format is plain JSON (nbformat 4).
"""

from __future__ import annotations

import argparse
import ast
import base64
import contextlib
import io
import json
import sys
from pathlib import Path
from typing import Any

from harps.core.errors import HarpsError


class NotebookError(HarpsError):
    """A cell raised; the message names the cell and the exception."""


def _figures_as_png() -> list[str]:
    """The open matplotlib figures as base64 PNGs, closing them (a cell's plots)."""
    if "matplotlib.pyplot" not in sys.modules:
        return []
    import matplotlib.pyplot as plt

    images = []
    for number in plt.get_fignums():
        buffer = io.BytesIO()
        plt.figure(number).savefig(buffer, format="png", dpi=80, bbox_inches="tight")
        images.append(base64.b64encode(buffer.getvalue()).decode("ascii"))
    plt.close("all")
    return images


def _run_cell(source: str, namespace: dict[str, Any]) -> tuple[str, Any]:
    """Run one cell; (printed text, value of a final expression or None)."""
    tree = ast.parse(source)
    last = tree.body[-1] if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    if last is not None:
        tree.body = tree.body[:-1]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(tree, "<cell>", "exec"), namespace)
        value = eval(compile(ast.Expression(last.value), "<cell>", "eval"), namespace) if last is not None else None
    return printed.getvalue(), value


def run_notebook(path: str | Path, *, write: bool = False) -> list[dict[str, Any]]:
    """Execute every code cell of ``path``; the outputs per code cell. :class:`NotebookError` on a failure."""
    path = Path(path)
    notebook = json.loads(path.read_text(encoding="utf-8"))
    namespace: dict[str, Any] = {"__name__": "__main__"}
    results = []
    count = 0
    for index, cell in enumerate(notebook["cells"]):
        if cell.get("cell_type") != "code":
            continue
        count += 1
        source = "".join(cell.get("source", []))
        try:
            printed, value = _run_cell(source, namespace)
        except Exception as exc:
            raise NotebookError(f"{path}: cell {index} (code cell {count}) raised {type(exc).__name__}: {exc}") from exc
        outputs: list[dict[str, Any]] = []
        if printed:
            outputs.append({"output_type": "stream", "name": "stdout", "text": printed.splitlines(keepends=True)})
        if value is not None:
            outputs.append(
                {
                    "output_type": "execute_result",
                    "execution_count": count,
                    "metadata": {},
                    "data": {"text/plain": repr(value).splitlines(keepends=True)},
                }
            )
        for png in _figures_as_png():
            outputs.append(
                {"output_type": "display_data", "metadata": {}, "data": {"image/png": png, "text/plain": ["<Figure>"]}}
            )
        cell["outputs"], cell["execution_count"] = outputs, count
        results.append(
            {
                "cell": index,
                "printed": printed,
                "value": value,
                "figures": sum(1 for o in outputs if o["output_type"] == "display_data"),
            }
        )
    if write:
        path.write_text(json.dumps(notebook, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebook")
    parser.add_argument("--write", action="store_true", help="store the outputs in the notebook")
    args = parser.parse_args(argv)
    try:
        results = run_notebook(args.notebook, write=args.write)
    except NotebookError as exc:
        sys.stderr.write(f"{exc}\n")
        return 1
    sys.stderr.write(f"{args.notebook}: {len(results)} code cells ran\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
