"""Every log and study report says what software made it: versions and HARPS's git commit."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from harps.analysis.session_log import load_session
from harps.core.mission.session import SessionConfig
from harps.core.mission.trial import TrialSpec, run_trial
from harps.core.provenance import BUILD_INFO, UNKNOWN, checkout_commit, describe_software, software_versions
from tests.support.paths import REPOSITORY

REPOSITORY = REPOSITORY
HAS_GIT = shutil.which("git") is not None and (REPOSITORY / ".git").exists()


def _git(*args: str, cwd: Path = REPOSITORY) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()


@pytest.mark.skipif(not HAS_GIT, reason="not a git checkout")
def test_the_running_code_reports_this_checkouts_commit() -> None:
    versions = software_versions()
    assert versions["harps_commit"] == _git("rev-parse", "HEAD")
    assert versions["harps_tree"] in ("clean", "modified")
    assert versions["harps"] != UNKNOWN
    assert versions["python"].count(".") == 2


def test_a_folder_that_is_not_a_harps_checkout_has_no_commit(tmp_path: Path) -> None:
    assert checkout_commit(tmp_path) is None
    if shutil.which("git"):
        _git("init", "-q", cwd=tmp_path)  # a repository, but not HARPS's: no pyproject.toml
        assert checkout_commit(tmp_path) is None


@pytest.mark.skipif(shutil.which("git") is None, reason="no git")
def test_a_checkout_reports_clean_then_modified(tmp_path: Path) -> None:
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'harps'\n")
    for args in (["init", "-q"], ["add", "."], ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x"]):
        _git(*args, cwd=tmp_path)
    commit = _git("rev-parse", "HEAD", cwd=tmp_path)
    assert checkout_commit(tmp_path) == (commit, "clean")
    (tmp_path / "pyproject.toml").write_text("changed\n")
    assert checkout_commit(tmp_path) == (commit, "modified")


@pytest.mark.skipif(not HAS_GIT, reason="not a git checkout")
def test_a_built_package_carries_its_commit_and_data(built_package: Path) -> None:
    info = json.loads((built_package / "harps" / "core" / BUILD_INFO).read_text())
    assert info["commit"] == _git("rev-parse", "HEAD")
    assert info["tree"] in ("clean", "modified")
    core = built_package / "harps" / "core"
    assert (core / "domain" / "scenarios" / "default.toml").is_file()
    assert len(list((core / "mission" / "foxglove_schemas").glob("*.json"))) == 4
    assert not list(built_package.rglob("*.ipynb"))  # examples stay in the repository
    code = "from harps.core.provenance import software_versions as v; import json; print(json.dumps(v()))"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env={"PYTHONPATH": str(built_package), "HOME": str(built_package), "PATH": "/nonexistent"},  # no git to run
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["harps_commit"] == info["commit"]


def test_every_log_and_report_line_carries_the_versions(tmp_path: Path) -> None:
    spec = TrialSpec(seed=1, session=SessionConfig(human="none").with_budget(simulations=50, particles=500))
    run_trial(spec, tmp_path / "t.mcap")
    logged = load_session(tmp_path / "t.mcap")["session"]["versions"].iloc[0]
    assert logged == software_versions()
    assert {"harps", "harps_commit", "harps_tree", "numpy", "numba", "mcap", "python"} <= set(logged)
    line = describe_software(logged)
    assert line.startswith(f"HARPS {logged['harps']} (")
    assert f"numba {logged['numba']}" in line
    if logged["harps_commit"] != UNKNOWN:
        assert f"commit {logged['harps_commit'][:12]}, {logged['harps_tree']}" in line
    assert describe_software({"harps": "1"}) == "HARPS 1 (commit unknown)"
