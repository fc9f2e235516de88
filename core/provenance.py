"""What software made a log or a report: the package versions and, when known, HARPS's git commit.

The commit is found, in this order:

1. the source checkout the running code lives in (running from the repository, or an editable
   install that links to it, as setuptools' strict mode does with symbolic links), read with
   ``git``: it is the code that runs, with "modified" when the tracked files differ from the commit;
2. the commit a wheel was built from, which the build writes into ``_build_info.json`` beside this
   module (see ``setup.py``);
3. the commit pip records for an install from a git URL (``direct_url.json``).

Otherwise it is "unknown": an install from an unpacked source archive has no history to read.
"""

from __future__ import annotations

import functools
import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path

BUILD_INFO = "_build_info.json"
"""The file a wheel build writes beside this module: ``{"commit": ..., "tree": ...}``."""

UNKNOWN = "unknown"

_HERE = Path(__file__).resolve().parent


def _git(root: Path, *args: str) -> str | None:
    try:
        run = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):  # no git on this machine, or it hung
        return None
    return run.stdout.strip() if run.returncode == 0 else None


def checkout_commit(root: Path) -> tuple[str, str] | None:
    """(commit, "clean" or "modified") of the HARPS checkout at ``root``, or None if it is not one."""
    if not (root / ".git").exists() or not (root / "pyproject.toml").is_file():
        return None  # never the commit of some other repository the install happens to sit in
    commit = _git(root, "rev-parse", "HEAD")
    if not commit:
        return None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return commit, UNKNOWN if status is None else ("modified" if status else "clean")


def _built_commit() -> tuple[str, str] | None:
    try:
        info = json.loads((_HERE / BUILD_INFO).read_text())
        return str(info["commit"]), str(info["tree"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _pip_vcs_commit() -> tuple[str, str] | None:
    try:
        text = metadata.distribution("harps").read_text("direct_url.json")
    except metadata.PackageNotFoundError:
        return None
    try:
        commit = json.loads(text or "{}").get("vcs_info", {}).get("commit_id")
    except (ValueError, AttributeError):
        return None
    return (str(commit), "clean") if commit else None


@functools.cache
def harps_commit() -> tuple[str, str]:
    """(the git commit of the running HARPS, "clean", "modified" or "unknown"); ("unknown", "unknown") if not known."""
    found = checkout_commit(_HERE.parent) or _built_commit() or _pip_vcs_commit()
    return found or (UNKNOWN, UNKNOWN)


def software_versions() -> dict[str, str]:
    """Versions of the software behind a log or a report, and HARPS's commit (see the module docstring)."""
    return dict(_software_versions())


@functools.cache
def _software_versions() -> tuple[tuple[str, str], ...]:
    out = {"python": platform.python_version()}
    for package in ("harps", "numpy", "numba", "mcap"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = UNKNOWN
    out["harps_commit"], out["harps_tree"] = harps_commit()
    return tuple(out.items())


def describe_software(versions: dict[str, str]) -> str:
    """One line for a report: "HARPS 0.1.0 (commit 0123456789ab, clean), Python 3.11.7, numpy 2.4.6, ..."."""
    commit, tree = versions.get("harps_commit", UNKNOWN), versions.get("harps_tree", UNKNOWN)
    where = "commit unknown" if commit == UNKNOWN else f"commit {commit[:12]}, {tree}"
    names = {"python": "Python", "numpy": "numpy", "numba": "numba", "mcap": "mcap"}
    parts = [f"HARPS {versions.get('harps', UNKNOWN)} ({where})"]
    parts += [f"{name} {versions[key]}" for key, name in names.items() if key in versions]
    return ", ".join(parts)
