"""Fixtures shared across the suite's packages."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]


def _set_writable(tree: Path, writable: bool) -> None:
    for folder, _, files in os.walk(tree):
        for path in [folder, *(os.path.join(folder, f) for f in files)]:
            mode = os.stat(path).st_mode
            os.chmod(path, mode | 0o200 if writable else mode & ~0o222)


@pytest.fixture(scope="session")
def built_package(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The package tree a wheel is made of (the build's ``build_py`` step, package data and the
    build's commit record included), in a read-only ``site-packages`` folder: put it on
    ``PYTHONPATH`` to import HARPS as installed."""
    root = tmp_path_factory.mktemp("install")
    site = root / "lib" / "python3" / "site-packages"
    egg = root / "egg-info"  # the build's metadata, kept out of the checkout (xdist workers build at once)
    egg.mkdir()
    proc = subprocess.run(
        [sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(egg), "build_py", "--build-lib", str(site)],
        cwd=REPOSITORY,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    _set_writable(site, False)
    yield site
    _set_writable(site, True)  # so the temporary folder can be removed
