"""The repository's promises: README commands match CI, logs/ stays out of git, core has no UI."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _readme_setup_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```(?:sh|bash)\n(.*?)```", text, re.S)
    assert block, "README must open with a shell block of the set-up commands"
    return [line for line in block.group(1).splitlines() if line.strip() and not line.startswith("#")]


def test_readme_has_exactly_two_setup_commands_and_ci_runs_the_test_one() -> None:
    commands = _readme_setup_commands()
    assert len(commands) == 2
    main_job, tests = commands
    assert "harps" in main_job and "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text()
    test_command = tests.split("&&")[-1].strip()
    assert test_command in ci, f"CI must run the README's test command: {test_command}"
    install = tests.split("&&")[1].strip()
    assert install in ci, f"CI must install the way the README says: {install}"


def test_core_never_imports_textual() -> None:
    for path in (ROOT / "core").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            assert not any(n.split(".")[0] in ("textual", "harps_tui") for n in names), path


def test_logs_folder_contents_are_ignored() -> None:
    ignore = (ROOT / ".gitignore").read_text().splitlines()
    assert "logs/*" in ignore and "!logs/README.md" in ignore
    assert (ROOT / "logs" / "README.md").exists()


def test_readme_python_examples_run() -> None:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
