"""The HARPS decision core, in layers (each imports only the ones above it):

- :mod:`harps.core.pomdp`: the generic engine (generative models, particle filters, POMCP);
- :mod:`harps.core.domain`: the robot's model of the HARPS world and its belief update;
- :mod:`harps.core.sim`: the simulated truth and the simulated human;
- :mod:`harps.core.mission`: the mission loop, its events, the recorder, trials, surveys;
- :mod:`harps.core.studies`: studies, their runner and the benchmark.

:mod:`harps.core.errors` holds the one error root every layer raises from, and
:mod:`harps.core.printable` the one way text from data is made safe for a terminal. Never imports Textual.
"""

import os
import sys
import tempfile
from pathlib import Path


def kernel_cache_dir(package: Path, environ: dict[str, str], home: Path, temp: Path) -> tuple[Path | None, str]:
    """Where numba should cache the compiled kernels, and a notice for the user ("" for none).

    None keeps numba's own choice: ``NUMBA_CACHE_DIR`` when the user set it, else beside the
    sources of a source checkout. An installed package (in site-packages) caches in the user's
    cache folder instead, so ``pip uninstall`` leaves nothing behind and a read-only install still
    imports; when that folder is read-only too (containers, HPC module stacks), in the system's
    temporary folder, with a notice.
    """
    if environ.get("NUMBA_CACHE_DIR"):
        return None, ""
    installed = any(part in ("site-packages", "dist-packages") for part in package.parts)
    if not installed and os.access(package, os.W_OK):
        return None, ""
    user = Path(environ.get("XDG_CACHE_HOME") or home / ".cache") / "harps" / "numba"
    shared = temp / f"harps-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    for folder in (user, shared):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError:
            continue
        notice = "" if folder == user else f"harps: compiled kernels are cached in {folder} (no writable cache folder)"
        return folder, notice
    return (
        None,
        "harps: no folder to cache compiled kernels in is writable; they are compiled in every process (slower start)",
    )


def _use_kernel_cache() -> bool:
    temp = Path(tempfile.gettempdir())
    try:
        home = Path.home()
    except RuntimeError:  # no HOME and no user database entry (some containers)
        home = temp
    folder, notice = kernel_cache_dir(Path(__file__).resolve().parent, dict(os.environ), home, temp)
    if folder is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba reads it when it is first imported
    if notice:
        sys.stderr.write(notice + "\n")
    return folder is not None or not notice


CACHE_KERNELS: bool = _use_kernel_cache()
"""Whether the compiled kernels are cached on disk (every ``njit`` in the core passes it as
``cache``): False only when no folder is writable, where numba would refuse to compile a
kernel declared cached."""
