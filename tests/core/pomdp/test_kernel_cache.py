"""Where the compiled kernels are cached: in a folder named by every source (numba alone would
keep a kernel whose callee in another module changed), under the user's cache folder, under
the temporary folder when the home folder is read-only, and old versions' folders pruned."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harps.core.pomdp.kernel_cache import CORE_SOURCES, IN_USE, KEPT_KERNEL_CACHES, kernel_cache_dir, sources_digest

READ_ONLY = Path("/sys/harps-test-home")
"""Nothing can be created under /sys, even by root: it stands for a read-only home folder."""


def _installed(tmp_path: Path) -> Path:
    package = tmp_path / "lib" / "python3.11" / "site-packages" / "harps" / "core"
    package.mkdir(parents=True)
    (package / "model.py").write_text("x = 1\n")
    return package


def test_the_cache_folder_is_named_by_every_source_so_an_edited_callee_gets_a_fresh_cache(tmp_path: Path) -> None:
    """numba checks a cached kernel against its own file only; a kernel of ``model.py`` inlining
    one of ``dynamics.py`` would keep the old callee. Any edited source moves the whole cache."""
    package = _installed(tmp_path)
    (package / "domain").mkdir()
    (package / "domain" / "dynamics.py").write_text("speed = 1.0\n")
    before = sources_digest(package)
    assert before == sources_digest(package)
    assert len(before) == 16
    folder, _ = kernel_cache_dir(package, {}, tmp_path / "home", tmp_path / "tmp")
    assert folder == tmp_path / "home" / ".cache" / "harps" / "numba" / before
    (package / "domain" / "dynamics.py").write_text("speed = 2.0\n")  # same size, other code
    after = sources_digest(package)
    assert after != before
    assert kernel_cache_dir(package, {}, tmp_path / "home", tmp_path / "tmp")[0] == folder.parent / after
    (package / "domain" / "dynamics.py").rename(package / "domain" / "motion.py")  # a moved module too
    assert sources_digest(package) not in (before, after)


def test_the_users_own_numba_cache_dir_is_the_root(tmp_path: Path) -> None:
    package = _installed(tmp_path)
    root = tmp_path / "mine"
    folder, notice = kernel_cache_dir(package, {"NUMBA_CACHE_DIR": str(root)}, tmp_path, tmp_path)
    assert folder == root / sources_digest(package)
    assert folder.is_dir()
    assert notice == ""
    # a worker process inherits the folder itself and uses it as it is
    assert kernel_cache_dir(package, {"NUMBA_CACHE_DIR": str(folder)}, tmp_path, tmp_path) == (folder, "")


def test_an_installed_package_caches_in_the_users_cache_folder(tmp_path: Path) -> None:
    package = _installed(tmp_path)
    folder, notice = kernel_cache_dir(package, {}, tmp_path / "home", tmp_path / "tmp")
    assert folder == tmp_path / "home" / ".cache" / "harps" / "numba" / sources_digest(package)
    assert folder.is_dir()
    assert notice == ""
    xdg, _ = kernel_cache_dir(package, {"XDG_CACHE_HOME": str(tmp_path / "xdg")}, tmp_path, tmp_path)
    assert xdg == tmp_path / "xdg" / "harps" / "numba" / sources_digest(package)


def test_old_versions_caches_are_pruned_to_the_most_recently_used(tmp_path: Path) -> None:
    root = tmp_path / "home" / ".cache" / "harps" / "numba"
    now = time.time()
    old = [root / f"{i:016x}" for i in range(KEPT_KERNEL_CACHES + 3)]
    for age, folder in enumerate(old):  # the first is the most recently used
        folder.mkdir(parents=True)
        os.utime(folder, (now - 7200 - age, now - 7200 - age))
    running = root / f"{99:016x}"
    running.mkdir()
    os.utime(running, (now - 10**6, now - 10**6))  # left long ago, but still running here
    fresh = root / f"{98:016x}"
    fresh.mkdir()  # another version, in use a moment ago
    other = root / "notes"
    other.mkdir()  # not a cache folder of ours
    numbas = [root / f"domain_{'a' * 40}", root / f"pomdp_{'b' * 40}"]  # numba's own, without a digest
    for folder in numbas:
        folder.mkdir()
    month = 31 * 86400
    os.utime(numbas[0], (now - month, now - month))
    for folder in old[:2]:
        os.utime(folder, (now, now))  # two of the old ones in use now
    used, _ = kernel_cache_dir(_installed(tmp_path), {}, tmp_path / "home", tmp_path / "tmp", digest=running.name)
    assert used == running
    left = sorted(f.name for f in root.iterdir())
    kept = {running.name, fresh.name, "notes", old[0].name, old[1].name, old[2].name}  # the four most recent
    kept.add(numbas[1].name)  # numba's own, used within the month
    assert KEPT_KERNEL_CACHES == 4
    assert set(left) == kept


def test_a_folder_a_running_process_holds_is_never_pruned(tmp_path: Path) -> None:
    root = tmp_path / "home" / ".cache" / "harps" / "numba"
    now = time.time()
    old = [root / f"{i:016x}" for i in range(KEPT_KERNEL_CACHES + 2)]
    for age, folder in enumerate(old):
        folder.mkdir(parents=True)
        os.utime(folder, (now - 7200 - age, now - 7200 - age))
    with open(old[-1] / IN_USE, "a") as lock:  # a process of that version, started two hours ago
        fcntl.flock(lock, fcntl.LOCK_SH)
        kernel_cache_dir(_installed(tmp_path), {}, tmp_path / "home", tmp_path / "tmp", digest=f"{99:016x}")
        assert old[-1].is_dir()
        assert not old[-2].exists()
    assert (root / f"{99:016x}" / IN_USE).is_file()  # and this process holds its own


def test_numbas_folders_in_the_users_own_root_are_left_alone(tmp_path: Path) -> None:
    root = tmp_path / "mine"
    theirs = root / f"project_{'c' * 40}"  # another numba project's cache under the same NUMBA_CACHE_DIR
    theirs.mkdir(parents=True)
    os.utime(theirs, (0, 0))
    kernel_cache_dir(_installed(tmp_path), {"NUMBA_CACHE_DIR": str(root)}, tmp_path, tmp_path)
    assert theirs.is_dir()


def test_a_folder_inherited_from_another_version_is_not_nested(tmp_path: Path) -> None:
    parent = tmp_path / "home" / ".cache" / "harps" / "numba" / f"{1:016x}"  # the parent process's version
    parent.mkdir(parents=True)
    package = _installed(tmp_path)
    folder, notice = kernel_cache_dir(package, {"NUMBA_CACHE_DIR": str(parent)}, tmp_path, tmp_path)
    assert folder == parent.parent / sources_digest(package)
    assert notice == ""


def test_an_editors_lock_file_or_an_unreadable_source_does_not_stop_the_import(tmp_path: Path) -> None:
    package = _installed(tmp_path)
    before = sources_digest(package)
    (package / ".#model.py").symlink_to("user@host.1234:1700000000")  # Emacs's lock: a dangling link
    (package / "not a module.py").write_text("x = 2\n")
    (package / "__pycache__").mkdir()
    (package / "__pycache__" / "cached.py").write_text("x = 3\n")
    (package / "folder.py").mkdir()
    assert sources_digest(package) == before
    (package / "gone.py").symlink_to(package / "nowhere.py")
    assert sources_digest(package) == before  # not a regular file: skipped
    (package / "model.py").chmod(0)
    try:
        assert len(sources_digest(package)) == 16  # unreadable (root reads it all the same)
    finally:
        (package / "model.py").chmod(0o644)


@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/kernel").exists(), reason="no read-only /sys")
def test_a_temporary_folder_root_someone_else_could_write_is_refused(tmp_path: Path) -> None:
    """numba's cache files are pickles: a folder under the shared temporary folder that others can
    write to could hand this process their code."""
    temp = tmp_path / "tmp"
    shared = temp / f"harps-numba-{os.getuid()}"
    shared.mkdir(parents=True)
    shared.chmod(0o777)
    package = _installed(tmp_path)
    folder, notice = kernel_cache_dir(package, {}, READ_ONLY, temp)
    assert folder is None
    assert "no folder" in notice
    shared.chmod(0o700)
    folder, notice = kernel_cache_dir(package, {}, READ_ONLY, temp)
    assert folder is not None
    assert folder.parent == shared
    assert str(folder) in notice
    assert (folder.stat().st_mode & 0o077) == 0


def test_numba_imported_before_harps_caches_in_the_digest_folder_too(tmp_path: Path) -> None:
    """numba reads NUMBA_CACHE_DIR when it is first imported and picks each kernel's cache when
    the kernel is declared: imported first, it must still be pointed at the digest folder."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(tmp_path))
    code = (
        "import numba\n"
        "from numba.core import config\n"
        "from harps.core.domain.geometry import points_in_polygon\n"
        "print(config.CACHE_DIR, points_in_polygon._cache._cache_path)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    folder, kernel = proc.stdout.split()
    expected = tmp_path / ".cache" / "harps" / "numba" / sources_digest(CORE_SOURCES)
    assert Path(folder) == expected
    assert Path(kernel).is_relative_to(expected)


@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/kernel").exists(), reason="no read-only /sys")
def test_a_read_only_install_and_home_fall_back_to_the_temporary_folder_with_a_notice(tmp_path: Path) -> None:
    folder, notice = kernel_cache_dir(_installed(tmp_path), {}, READ_ONLY, tmp_path)
    assert folder is not None
    assert folder.parent.parent == tmp_path
    assert folder.parent.name.startswith("harps-numba-")
    assert notice.count("\n") == 0
    assert str(folder) in notice
    nothing, notice = kernel_cache_dir(_installed(tmp_path / "b"), {}, READ_ONLY, READ_ONLY)
    assert nothing is None
    assert "no folder" in notice
    unwritable = {"NUMBA_CACHE_DIR": str(READ_ONLY)}  # the user's own folder, read-only
    nothing, notice = kernel_cache_dir(_installed(tmp_path / "c"), unwritable, tmp_path, tmp_path)
    assert nothing is None
    assert "no folder" in notice


def _run_installed(package: Path, home: Path, temp: Path) -> subprocess.CompletedProcess[str]:
    """Import HARPS from the installed tree ``package`` with ``home`` and ``temp`` as the home and
    temporary folders, compile a kernel and print where harps is, whether kernels are cached, and
    the kernel's answer."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(home), TMPDIR=str(temp), PYTHONPATH=str(package))
    code = (  # tempfile would fall back to /tmp when TMPDIR is unusable: its folder is set outright
        f"import tempfile; tempfile.tempdir = {str(temp)!r}\n"
        "import numpy as np, harps\n"
        "from harps.core.domain.geometry import CACHE_KERNELS, points_in_polygon\n"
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
    assert Path(where).is_relative_to(built_package)
    assert cached == "True"
    assert inside == "[True, False]"
    assert any((tmp_path).glob("harps-numba-*/*/**/*.nbi"))  # the kernels were cached there
    assert not any(built_package.rglob("*.nbi"))  # and nothing was left in the install


@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/kernel").exists(), reason="no read-only /sys")
def test_with_no_writable_folder_at_all_the_kernels_compile_uncached_with_a_notice(built_package: Path) -> None:
    """An installed copy (the build's own package tree) with home and temporary folder read-only:
    no cache, one line saying so, and kernels that compile and run."""
    proc = _run_installed(built_package, READ_ONLY, READ_ONLY)
    assert proc.returncode == 0, proc.stderr
    where, cached, inside = proc.stdout.strip().split(" ", 2)
    assert Path(where).is_relative_to(built_package)
    assert cached == "False"
    assert inside == "[True, False]"
    notices = [line for line in proc.stderr.splitlines() if line.startswith("harps:")]
    assert len(notices) == 1
    assert "compiled in every process" in notices[0]


def test_importing_the_error_root_creates_no_file_and_prints_nothing(tmp_path: Path) -> None:
    """Only a module that defines kernels claims a cache folder: the rest of the core imports
    without touching the disk, the environment or the terminal."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(tmp_path))
    code = "import os, harps.core, harps.core.errors, harps.core.printable; print('NUMBA_CACHE_DIR' in os.environ)"
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "False\n"
    assert proc.stderr == ""
    assert list(tmp_path.iterdir()) == []
