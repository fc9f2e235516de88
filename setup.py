"""What pyproject.toml cannot declare: the packages, found under the folders that map onto
``harps`` (so a new subpackage can never be left out of the wheel), and the one build step: a
wheel records the git commit it was built from, in ``harps/core/_build_info.json``, for the
metadata of every log and report (see ``core/provenance.py``, which reads it, and finds the
commit the same way here)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
PACKAGE_DIRS = {"harps": "harps_tui", "harps.core": "core", "harps.analysis": "analysis"}
"""Import name -> source folder: the same mapping as ``[tool.setuptools.package-dir]``."""


def find_packages() -> list[str]:
    """Every package under the mapped folders: each folder (``__pycache__`` aside) with an ``__init__.py``."""
    found = set()
    for name, folder in PACKAGE_DIRS.items():
        for init in sorted((ROOT / folder).rglob("__init__.py")):
            parts = init.parent.relative_to(ROOT / folder).parts
            if "__pycache__" not in parts:
                found.add(".".join((name, *parts)))
    return sorted(found)


def _provenance() -> ModuleType:
    # The module uses the standard library only: it is loaded from its file, before harps is installed.
    spec = importlib.util.spec_from_file_location("_harps_provenance", ROOT / "core" / "provenance.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPyWithCommit(build_py):
    """``build_py`` that also writes the checkout's commit into the built package (none from an sdist)."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # an editable install reads the checkout itself
            return
        provenance = _provenance()
        found = provenance.checkout_commit(ROOT)
        target = Path(self.build_lib) / "harps" / "core" / provenance.BUILD_INFO
        if found is None:  # and no record left from an earlier build in the same folder
            target.unlink(missing_ok=True)
            return
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps({"commit": found[0], "tree": found[1]}) + "\n")


setup(packages=find_packages(), cmdclass={"build_py": BuildPyWithCommit})
