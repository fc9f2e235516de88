"""The repository's promises: README commands match CI, logs/ stays out of git, core has no UI."""

from __future__ import annotations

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
    assert "harps" in main_job
    assert "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text()
    test_command = tests.split("&&")[-1].strip()
    assert test_command in ci, f"CI must run the README's test command: {test_command}"
    install = tests.split("&&")[1].strip()
    assert install in ci, f"CI must install the way the README says: {install}"


def test_logs_folder_contents_are_ignored() -> None:
    ignore = (ROOT / ".gitignore").read_text().splitlines()
    assert "logs/*" in ignore
    assert "!logs/README.md" in ignore
    assert (ROOT / "logs" / "README.md").exists()


def test_the_example_scripts_sketches_lie_on_the_landmarks_they_name() -> None:
    """A sketch in the example called like a scenario region must overlap that region: examples
    that draw the "Pond" on the farm teach the wrong map."""
    from shapely.geometry import Polygon

    from harps.core.domain.scenario import load_scenario

    regions = {r.name.casefold(): Polygon(r.polygon) for r in load_scenario("default").regions}
    text = (ROOT / "examples" / "operator.harps").read_text()
    vertices: list[tuple[float, float]] = []
    sketches: dict[str, list[tuple[float, float]]] = {}
    for line in text.splitlines():
        words = line.split()
        if words[:2] == ["type", "v"]:
            vertices.append((float(words[2]), float(words[3])))
        elif words[:2] == ["type", "done"]:
            sketches[words[2]], vertices = vertices, []
        elif words[:2] == ["type", "sketch"]:
            pairs = [w.split(",") for w in words[3:] if "," in w]
            sketches[words[2]] = [(float(x), float(y)) for x, y in pairs]
    named = {label: points for label, points in sketches.items() if label.casefold() in regions}
    assert set(named) == {"Pond", "Woods"}
    for label, points in named.items():
        drawn = Polygon(points)
        region = regions[label.casefold()]
        assert drawn.intersection(region).area > 0.5 * drawn.area, label
