"""The import rules of the layers: each part of the core and of the front end imports only the
layers above it.

Read from the sources (every import, module level or inside a function), so a forbidden import
fails here before it can become a cycle or a leak of the truth into the robot's model.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = {"core": "harps.core", "analysis": "harps.analysis", "harps_tui": "harps"}
"""Source folder -> the import name it installs as (pyproject.toml's package-dir)."""

AGENT_MODEL = ("harps.core.domain.model", "harps.core.domain.target_filter", "harps.core.planning")
"""The robot's own model, belief and deciding: the simulated truth must not read them."""

CORE = ("harps.core",)

LAYERS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # layer: (harps modules it may import, third-party packages it may import)
    "harps.core": ((), ()),  # the package itself: its __init__ imports nothing
    "harps.core.errors": ((), ()),
    "harps.core.printable": ((), ()),
    "harps.core.provenance": ((), ()),
    "harps.core.pomdp": (("harps.core.errors", "harps.core.pomdp"), ("numpy", "numba")),
    "harps.core.domain": (
        ("harps.core.errors", "harps.core.pomdp", "harps.core.domain"),
        ("numpy", "numba", "scipy", "shapely", "rich"),  # rich: only to validate a region's colour name
    ),
    "harps.core.planning": (
        ("harps.core.errors", "harps.core.pomdp", "harps.core.domain", "harps.core.planning"),
        ("numpy", "numba"),
    ),
    "harps.core.sim": (
        ("harps.core.errors", "harps.core.pomdp", "harps.core.domain", "harps.core.sim"),
        ("numpy", "numba"),
    ),
    "harps.core.mission": (
        (
            "harps.core.errors",
            "harps.core.provenance",
            "harps.core.pomdp",
            "harps.core.domain",
            "harps.core.planning",
            "harps.core.sim",
            "harps.core.mission",
        ),
        ("numpy", "numba", "mcap"),
    ),
    "harps.core.studies": (CORE, ("numpy", "numba", "distributed")),
    "harps.analysis": (
        (*CORE, "harps.analysis"),
        ("numpy", "pandas", "scipy", "mcap", "zstandard", "matplotlib", "rich"),
    ),
    # The front end. The package's own modules only start the command line.
    "harps": (("harps.cli.main",), ()),
    # Canvases are text: no Textual, no app.
    "harps.render": ((*CORE, "harps.render"), ("numpy", "rich", "shapely")),
    "harps.console": (
        (*CORE, "harps.analysis", "harps.render", "harps.console"),
        ("textual", "rich", "numpy", "shapely"),
    ),
    # The replay viewer shares the console's widgets and screens (one look), never its app or session.
    "harps.replay": (
        (*CORE, "harps.analysis", "harps.render", "harps.replay", "harps.console.widgets", "harps.console.screens"),
        ("textual", "rich", "numpy", "pandas"),  # pandas: the log's frames
    ),
    # The command line reaches the console and the replay viewer only through their app factories
    # (and the scripted-trial driver, which runs the console the factory builds).
    "harps.cli": (
        (*CORE, "harps.analysis", "harps.cli", "harps.console.app", "harps.console.script", "harps.replay.app"),
        ("rich", "numpy"),
    ),
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT)
    parts = [FOLDERS[rel.parts[0]], *rel.parts[1:]]
    parts[-1] = parts[-1].removesuffix(".py")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _folder(module: str) -> Path | None:
    """The source folder of a harps package, or None when ``module`` is not one."""
    for folder, name in FOLDERS.items():
        if module == name or module.startswith(name + "."):
            path = (
                ROOT / folder / Path(*module.removeprefix(name).strip(".").split("."))
                if module != name
                else ROOT / folder
            )
            return path if path.is_dir() else None
    return None


def _imports(path: Path) -> list[str]:
    """Every module the source file ``path`` imports (see :func:`_imports_of`)."""
    module = _module_name(path)
    return _imports_of(path.read_text(), module, module if path.name == "__init__.py" else module.rpartition(".")[0])


def _imports_of(source: str, module: str, package: str) -> list[str]:
    """Every module ``source`` (module ``module`` of ``package``) imports, absolute: relative imports
    resolved, ``from package import module`` named as the module, ``importlib.import_module("...")``
    included."""
    names: list[str] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            if base.startswith("harps") and _folder(base) is not None:
                names.extend(f"{base}.{a.name}" for a in node.names)  # a submodule, or a name the package exports
            else:
                names.append(base)
        elif (
            isinstance(node, ast.Call)
            and ast.unparse(node.func) in ("importlib.import_module", "import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.append(node.args[0].value)
    return names


def _layer(module: str) -> str:
    return max((layer for layer in LAYERS if module == layer or module.startswith(layer + ".")), key=len)


def _within(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violations(module: str, imports: list[str]) -> list[str]:
    """What ``module`` may not import of ``imports``, by the rules of its layer."""
    layer = _layer(module)
    harps_allowed, packages_allowed = LAYERS[layer]
    found = []
    for name in imports:
        top = name.split(".")[0]
        if name == "__future__" or top in sys.stdlib_module_names:
            continue
        if top != "harps":
            if top not in packages_allowed:
                found.append(f"{module} ({layer}) imports the package {top}")
        elif not _within(name, harps_allowed):
            found.append(f"{module} ({layer}) imports {name}")
        elif layer == "harps.core.sim" and _within(name, AGENT_MODEL):
            found.append(f"{module}: the simulated truth imports the robot's model ({name})")
    return found


SOURCES = sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_each_module_imports_only_what_its_layer_may(path: Path) -> None:
    assert violations(_module_name(path), _imports(path)) == []


def test_the_rules_see_every_layer_and_no_source_is_left_out() -> None:
    layers = {_layer(_module_name(p)) for p in SOURCES}
    assert layers == set(LAYERS)
    subfolders = {p.relative_to(ROOT / "core").parts[0] for p in (ROOT / "core").rglob("*.py")}
    assert subfolders == {
        "__init__.py",
        "errors.py",
        "printable.py",
        "provenance.py",
        "pomdp",
        "domain",
        "planning",
        "sim",
        "mission",
        "studies",
    }


def test_the_front_end_is_only_rooms() -> None:
    """``harps_tui/`` (the ``harps`` package) holds its entry points and subpackages, nothing else."""
    top = ROOT / "harps_tui"
    files = {p.name for p in top.iterdir() if p.is_file()}
    assert files == {"__init__.py", "__main__.py", "py.typed"}
    rooms = {p.name for p in top.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert rooms == {"cli", "console", "render", "replay"}
    assert all((top / room / "__init__.py").is_file() for room in rooms)


@pytest.mark.parametrize(
    ("module", "name"),
    [
        ("harps.core.pomdp.belief", "harps.core.domain.model"),  # the engine knows no HARPS
        ("harps.core.pomdp.pomcp", "pandas"),
        ("harps.core.domain.model", "harps.core.mission.session"),  # upwards
        ("harps.core.sim.world", "harps.core.domain.model"),  # the truth reads the robot's model
        ("harps.core.sim.world", "harps.core.domain.target_filter"),
        ("harps.core.mission.session", "harps.core.studies.bench"),
        ("harps.core.mission.session", "textual"),  # the core never imports Textual
        ("harps.analysis.metrics", "harps.console.app"),  # nor does the analysis import the console
        ("harps.core.errors", "harps.core.pomdp"),
        ("harps.core.domain.model", "harps.core.planning.decision_maker"),  # the world model does not decide
        ("harps.core.planning.questions", "harps.core.sim.world"),  # deciding never reads the truth
        ("harps.render.map", "harps.console.app"),  # canvases never import the app
        ("harps.render.canvas", "textual"),
        ("harps.cli.sim_command", "harps.console.controller"),  # the command line: the factory only
        ("harps.cli.main", "harps.console.widgets"),
        ("harps.replay.app", "harps.console.controller"),
        ("harps.console.app", "harps.cli.main"),  # the console does not reach back into the command line
    ],
)
def test_a_forbidden_import_is_caught(module: str, name: str) -> None:
    assert violations(module, [name])


def test_every_way_of_importing_is_seen() -> None:
    """By package, inside a function, relative, and by importlib: all are named in full."""
    text = (
        "import importlib\nfrom harps.core.domain import model\nfrom ..planning import questions\n"
        "from . import human\nfrom harps.core import errors\n"
        "def f():\n    import harps.core.domain.target_filter as t\n"
        "    return importlib.import_module('harps.core.planning.decision_maker')\n"
    )
    names = _imports_of(text, "harps.core.sim.probe", "harps.core.sim")
    for name in (
        "harps.core.domain.model",
        "harps.core.planning.questions",
        "harps.core.sim.human",
        "harps.core.errors",
        "harps.core.domain.target_filter",
        "harps.core.planning.decision_maker",
    ):
        assert name in names, name
    assert "harps.core" not in names  # the package a module is taken from is not itself imported
    found = violations("harps.core.sim.probe", names)
    assert len(found) == 4  # the model and the filter read, the planning layer imported twice
    assert sum("the robot's model" in f for f in found) == 2


def test_allowed_imports_pass() -> None:
    assert violations("harps.core.sim.world", ["harps.core.domain.flight", "numpy", "math"]) == []
    assert violations("harps.core.studies.bench", ["harps.core.mission.session", "harps.core.domain.model"]) == []
