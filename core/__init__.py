"""The HARPS decision core, in layers (each imports only the ones above it):

- :mod:`harps.core.pomdp`: the generic engine (generative models, particle filters, POMCP);
- :mod:`harps.core.domain`: the robot's model of the HARPS world and its belief update;
- :mod:`harps.core.sim`: the simulated truth and the simulated human;
- :mod:`harps.core.mission`: the mission loop, its events, the recorder, trials, surveys;
- :mod:`harps.core.studies`: studies, their runner and the benchmark.

:mod:`harps.core.errors` holds the one error root every layer raises from, and
:mod:`harps.core.printable` the one way text from data is made safe for a terminal. Never imports Textual.
"""

import hashlib
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

KEPT_KERNEL_CACHES = 4
"""How many cache folders of other versions of the sources a cache root keeps (the most recently
used), besides the running version's; older ones are deleted once unused for an hour."""

_DIGEST = re.compile(r"[0-9a-f]{16}")
_NUMBA_FOLDER = re.compile(r"\w+_[0-9a-f]{40}")
"""A folder numba itself makes in a cache root for one source folder: in our roots only a cache
not named by a digest makes them, so they are deleted once unused for an hour."""


def sources_digest(package: Path) -> str:
    """A digest of every Python source under ``package`` (16 hex digits), naming its kernel cache.

    numba checks a cached kernel only against its own file's time stamp and size, while kernels
    inline and call kernels of other modules: a kernel cached before such a callee changed would
    run the old callee's code. Keyed by every source, a changed callee gets a cache of its own.
    """
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0")
        digest.update(source.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def kernel_cache_dir(
    package: Path, environ: dict[str, str], home: Path, temp: Path, digest: str | None = None
) -> tuple[Path | None, str]:
    """Where numba should cache the compiled kernels, and a notice for the user ("" for none).

    The folder is named by :func:`sources_digest` of ``package`` (or ``digest``) inside a root:
    ``NUMBA_CACHE_DIR`` when the user set it (a folder already named by this digest, as a worker
    process inherits it, is used as it is), else the user's cache folder
    (``$XDG_CACHE_HOME/harps/numba``), so ``pip uninstall`` leaves nothing in site-packages and a
    read-only install still imports; when that folder is read-only too (containers, HPC module
    stacks), the system's temporary folder, with a notice. None (with a notice) when no folder is
    writable: the kernels are then compiled in every process.
    """
    digest = digest or sources_digest(package)
    chosen = environ.get("NUMBA_CACHE_DIR")
    if chosen:
        roots = [Path(chosen).parent] if Path(chosen).name == digest else [Path(chosen)]
    else:
        user = Path(environ.get("XDG_CACHE_HOME") or home / ".cache") / "harps" / "numba"
        roots = [user, temp / f"harps-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"]
    for root in roots:
        folder = root / digest
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=folder):
                pass
            os.utime(folder)  # the folder's time says when these sources last ran
        except OSError:
            continue
        if not chosen:
            _prune(root, keep=folder)
        if chosen or root == roots[0]:
            return folder, ""
        return folder, f"harps: compiled kernels are cached in {folder} (no writable cache folder)"
    return (
        None,
        "harps: no folder to cache compiled kernels in is writable; they are compiled in every process (slower start)",
    )


def _prune(root: Path, keep: Path) -> None:
    """Delete the cache folders of other source versions in ``root`` beyond the
    :data:`KEPT_KERNEL_CACHES` most recently used, and numba's own folders there, once unused for
    an hour (a process of that version may still be running)."""
    try:
        folders = [f for f in root.iterdir() if f != keep and f.is_dir()]
        others = sorted((f for f in folders if _DIGEST.fullmatch(f.name)), key=lambda f: -f.stat().st_mtime)
        undigested = [f for f in folders if _NUMBA_FOLDER.fullmatch(f.name)]
        for folder in others[KEPT_KERNEL_CACHES:] + undigested:
            if time.time() - folder.stat().st_mtime > 3600:
                shutil.rmtree(folder, ignore_errors=True)
    except OSError:
        pass  # a cache root being tidied by another process; the next start tidies it


def _use_kernel_cache() -> bool:
    temp = Path(tempfile.gettempdir())
    try:
        home = Path.home()
    except RuntimeError:  # no HOME and no user database entry (some containers)
        home = temp
    folder, notice = kernel_cache_dir(Path(__file__).resolve().parent, dict(os.environ), home, temp)
    if folder is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba reads it when it is first imported
        config = sys.modules.get("numba.core.config")
        if config is not None:  # numba was imported first: it read its configuration already
            config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    if notice:
        sys.stderr.write(notice + "\n")
    return folder is not None


CACHE_KERNELS: bool = _use_kernel_cache()
"""Whether the compiled kernels are cached on disk (every ``njit`` in the core passes it as
``cache``): False only when no folder is writable, where numba would refuse to compile a
kernel declared cached."""
