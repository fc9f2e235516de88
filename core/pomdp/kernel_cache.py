"""Where numba caches the compiled kernels: one folder per version of the core's sources.

Nothing happens on import: the modules that define kernels call :func:`cache_kernels` once, at
their own import, to claim the folder before their first ``njit``.
"""

import contextlib
import functools
import hashlib
import os
import re
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO

try:
    import fcntl
except ImportError:  # not on Windows: there a folder's time alone says whether it is in use
    fcntl = None  # type: ignore[assignment]

CORE_SOURCES = Path(__file__).resolve().parent.parent
"""The folder of ``harps.core``: every source in it names the kernel cache."""

KEPT_KERNEL_CACHES = 4
"""How many cache folders of other versions of the sources a cache root keeps (the most recently
used), besides the running version's; older ones are deleted once unused for an hour and held by
no process."""

UNUSED_S = 3600.0
"""How long a cache folder of another version must have gone unused before it may be deleted."""

NUMBA_FOLDER_UNUSED_S = 30 * 86400.0
"""The same for a folder numba itself made in one of our cache roots (a cache not named by a
digest, such as an older HARPS's): an install that only loads its kernels never touches it."""

IN_USE = ".in-use"
"""The file in a cache folder that every process using the folder holds a shared lock on."""

_DIGEST = re.compile(r"[0-9a-f]{16}")
_NUMBA_FOLDER = re.compile(r"\w+_[0-9a-f]{40}")
_held: list[IO[str]] = []  # the locks on this process's cache folder, held for its life


def _sources(package: Path) -> Iterator[Path]:
    """The Python modules under ``package``: regular files named like importable modules (an
    editor's lock file, ``.#model.py``, is neither)."""
    for folder, subfolders, files in os.walk(package):
        subfolders[:] = [d for d in subfolders if d.isidentifier() and d != "__pycache__"]
        for name in files:
            path = Path(folder) / name
            if name.endswith(".py") and name[:-3].isidentifier() and path.is_file():
                yield path


def sources_digest(package: Path) -> str:
    """A digest of every Python source under ``package`` (16 hex digits), naming its kernel cache.

    numba checks a cached kernel only against its own file's time stamp and size, while kernels
    inline and call kernels of other modules: a kernel cached before such a callee changed would
    run the old callee's code. Keyed by every source, a changed callee gets a cache of its own.
    A source that cannot be read counts by its error, so the import goes on.
    """
    digest = hashlib.sha256()
    for source in sorted(_sources(package)):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0")
        try:
            digest.update(source.read_bytes())
        except OSError as exc:
            digest.update(f"unreadable {exc.errno}".encode())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def _private(path: Path) -> bool:
    """Whether ``path`` is a folder of this user's that nobody else can write to: numba's cache
    files are pickles, so a folder under the shared temporary folder must not be another's."""
    if not hasattr(os, "getuid"):
        return True
    info = path.lstat()
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and not info.st_mode & 0o022


def _claim(root: Path, folder: Path, shared_root: bool) -> bool:
    """Make ``folder`` and hold its :data:`IN_USE` lock for this process's life; False when it
    cannot be written, or, under a ``shared_root``, when it or its root is not this user's alone."""
    for _attempt in range(2):  # a folder another process deleted just then is made again
        try:
            if shared_root:
                root.mkdir(mode=0o700, parents=True, exist_ok=True)
                folder.mkdir(mode=0o700, exist_ok=True)
                if not (_private(root) and _private(folder)):
                    return False
            else:
                folder.mkdir(parents=True, exist_ok=True)
            lock = open(folder / IN_USE, "a")  # noqa: SIM115  # held, not closed: the lock lives with it
        except FileNotFoundError:
            continue
        except OSError:
            return False
        if fcntl is not None:
            with contextlib.suppress(OSError):  # a file system without locks: the folder's time still counts
                fcntl.flock(lock, fcntl.LOCK_SH)
        _held.append(lock)
        with contextlib.suppress(OSError):
            os.utime(folder)  # the folder's time says when these sources last ran
        return True
    return False


def _in_use(folder: Path) -> bool:
    """Whether a process holds ``folder``'s :data:`IN_USE` lock."""
    if fcntl is None:
        return False
    try:
        with open(folder / IN_USE, "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released when the file closes
    except BlockingIOError:
        return True
    except OSError:
        return False
    return False


def _prune(root: Path, keep: Path, ours: bool) -> None:
    """Delete the cache folders of other source versions in ``root`` beyond the
    :data:`KEPT_KERNEL_CACHES` most recently used, once unused for :data:`UNUSED_S` and held by
    no process; in a root of ours (not the user's ``NUMBA_CACHE_DIR``), numba's own folders too,
    once unused for :data:`NUMBA_FOLDER_UNUSED_S`."""
    try:
        folders = [f for f in root.iterdir() if f != keep and f.is_dir() and not f.is_symlink()]
        versions = sorted((f for f in folders if _DIGEST.fullmatch(f.name)), key=lambda f: -f.stat().st_mtime)
        stale = [(f, UNUSED_S) for f in versions[KEPT_KERNEL_CACHES:]]
        if ours:
            stale += [(f, NUMBA_FOLDER_UNUSED_S) for f in folders if _NUMBA_FOLDER.fullmatch(f.name)]
        for folder, unused in stale:
            if time.time() - folder.stat().st_mtime > unused and not _in_use(folder):
                shutil.rmtree(folder, ignore_errors=True)
    except OSError:
        pass  # a cache root being tidied by another process; the next start tidies it


def kernel_cache_dir(
    package: Path, environ: dict[str, str], home: Path, temp: Path, digest: str | None = None
) -> tuple[Path | None, str]:
    """Where numba should cache the compiled kernels, and a notice for the user ("" for none).

    The folder is named by :func:`sources_digest` of ``package`` (or ``digest``) inside a root:
    ``NUMBA_CACHE_DIR`` when the user set it (one named by a digest, as a worker process inherits
    it, stands for its parent), else the user's cache folder (``$XDG_CACHE_HOME/harps/numba``),
    so ``pip uninstall`` leaves nothing in site-packages and a read-only install still imports;
    when that folder is read-only too (containers, HPC module stacks), a folder of this user's
    alone in the system's temporary folder, with a notice. None (with a notice) when no folder
    is usable: the kernels are then compiled in every process.
    """
    digest = digest or sources_digest(package)
    chosen = environ.get("NUMBA_CACHE_DIR")
    inherited = bool(chosen) and _DIGEST.fullmatch(Path(str(chosen)).name) is not None
    if chosen:
        roots = [Path(chosen).parent if inherited else Path(chosen)]
    else:
        user = Path(environ.get("XDG_CACHE_HOME") or home / ".cache") / "harps" / "numba"
        roots = [user, temp / f"harps-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"]
    for root in roots:
        folder = root / digest
        if not _claim(root, folder, shared_root=not chosen and root.is_relative_to(temp)):
            continue
        if not inherited:  # a worker's parent has tidied the root already
            _prune(root, keep=folder, ours=not chosen)
        if chosen or root == roots[0]:
            return folder, ""
        return folder, f"harps: compiled kernels are cached in {folder} (no writable cache folder)"
    return (
        None,
        "harps: no folder to cache compiled kernels in is writable; they are compiled in every process (slower start)",
    )


@functools.cache
def cache_kernels() -> bool:
    """Claim this process's kernel cache folder (once) and say whether compiled kernels are cached
    on disk: every ``njit`` in the core passes the answer as ``cache``. False only when no folder
    is writable, where numba would refuse to compile a kernel declared cached. Called by the
    modules that define kernels, so importing anything else creates no file and prints nothing."""
    temp = Path(tempfile.gettempdir())
    try:
        home = Path.home()
    except RuntimeError:  # no HOME and no user database entry (some containers)
        home = temp
    folder, notice = kernel_cache_dir(CORE_SOURCES, dict(os.environ), home, temp)
    if folder is not None:
        config = sys.modules.get("numba.core.config")
        if config is None:
            os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba reads it when first imported; workers inherit it
        else:  # numba was imported first: a changed environment would make it re-read every setting
            config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    if notice:
        sys.stderr.write(notice + "\n")
    return folder is not None
