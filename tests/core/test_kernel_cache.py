"""Where the compiled kernels are cached: beside a source checkout, in the user's cache folder for
an installed package, in the temporary folder when the install and the home folder are read-only."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from harps.core import kernel_cache_dir

READ_ONLY = Path("/sys/harps-test-home")
"""Nothing can be created under /sys, even by root: it stands for a read-only home folder."""


def _installed(tmp_path: Path) -> Path:
    package = tmp_path / "lib" / "python3.11" / "site-packages" / "harps" / "core"
    package.mkdir(parents=True)
    return package


def test_the_users_own_numba_cache_dir_wins(tmp_path: Path) -> None:
    assert kernel_cache_dir(_installed(tmp_path), {"NUMBA_CACHE_DIR": "/x"}, tmp_path, tmp_path) == (None, "")


def test_a_source_checkout_caches_beside_its_sources(tmp_path: Path) -> None:
    (tmp_path / "core").mkdir()
    assert kernel_cache_dir(tmp_path / "core", {}, tmp_path / "home", tmp_path) == (None, "")


def test_an_installed_package_caches_in_the_users_cache_folder(tmp_path: Path) -> None:
    folder, notice = kernel_cache_dir(_installed(tmp_path), {}, tmp_path / "home", tmp_path / "tmp")
    assert folder == tmp_path / "home" / ".cache" / "harps" / "numba" and folder.is_dir() and notice == ""
    folder, _ = kernel_cache_dir(
        _installed(tmp_path / "b"), {"XDG_CACHE_HOME": str(tmp_path / "xdg")}, tmp_path, tmp_path
    )
    assert folder == tmp_path / "xdg" / "harps" / "numba"


@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/kernel").exists(), reason="no read-only /sys")
def test_a_read_only_install_and_home_fall_back_to_the_temporary_folder_with_a_notice(tmp_path: Path) -> None:
    folder, notice = kernel_cache_dir(_installed(tmp_path), {}, READ_ONLY, tmp_path)
    assert folder is not None and folder.parent == tmp_path and folder.name.startswith("harps-numba-")
    assert notice.count("\n") == 0 and str(folder) in notice
    nothing, notice = kernel_cache_dir(_installed(tmp_path / "b"), {}, READ_ONLY, READ_ONLY)
    assert nothing is None and "no folder" in notice


def _run_installed(package: Path, home: Path, temp: Path) -> subprocess.CompletedProcess[str]:
    """Import HARPS from the installed tree ``package`` with ``home`` and ``temp`` as the home and
    temporary folders, compile a kernel and print where harps is, whether kernels are cached, and
    the kernel's answer."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(home), TMPDIR=str(temp), PYTHONPATH=str(package))
    code = (  # tempfile would fall back to /tmp when TMPDIR is unusable: its folder is set outright
        f"import tempfile; tempfile.tempdir = {str(temp)!r}\n"
        "import numpy as np, harps\n"
        "from harps.core import CACHE_KERNELS\n"
        "from harps.core.domain.geometry import points_in_polygon\n"
        "square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])\n"
        "inside = points_in_polygon(np.array([[0.5, 0.5], [2.0, 2.0]]), square).tolist()\n"
        "print(harps.__file__, CACHE_KERNELS, inside)\n"
    )
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)


def test_a_read_only_install_with_a_read_only_home_imports_compiles_and_caches_in_the_temporary_folder(
    tmp_path: Path, built_package: Path
) -> None:
    """The import that crashed with "cannot cache function ... no locator available"."""
    proc = _run_installed(built_package, READ_ONLY, tmp_path)
    assert proc.returncode == 0, proc.stderr
    where, cached, inside = proc.stdout.strip().split(" ", 2)
    assert Path(where).is_relative_to(built_package) and cached == "True" and inside == "[True, False]"
    assert any((tmp_path).glob("harps-numba-*/**/*.nbi"))  # the kernels were cached there
    assert not any(built_package.rglob("*.nbi"))  # and nothing was left in the install


@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/kernel").exists(), reason="no read-only /sys")
def test_with_no_writable_folder_at_all_the_kernels_compile_uncached_with_a_notice(built_package: Path) -> None:
    """An installed copy (the build's own package tree) with home and temporary folder read-only:
    no cache, one line saying so, and kernels that compile and run."""
    proc = _run_installed(built_package, READ_ONLY, READ_ONLY)
    assert proc.returncode == 0, proc.stderr
    where, cached, inside = proc.stdout.strip().split(" ", 2)
    assert Path(where).is_relative_to(built_package) and cached == "False" and inside == "[True, False]"
    notices = [line for line in proc.stderr.splitlines() if line.startswith("harps:")]
    assert len(notices) == 1 and "compiled in every process" in notices[0]
