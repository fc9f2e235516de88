"""Where a command's output goes: its output paths checked before the work starts, so a folder it
cannot write to is refused in one line at once, not after a trial or a study has run, with what
the refusal means (:func:`os_problem`); and the console its human-readable report is printed on."""

from __future__ import annotations

import errno
import json
import sys
import tempfile
from pathlib import Path

from rich.console import Console

_OS_PROBLEMS = {
    errno.ENOSPC: "the disk is full; free some space (what was written so far stays readable)",
    errno.EDQUOT: "the disk quota is used up; free some space (what was written so far stays readable)",
    errno.EACCES: "permission denied: choose a folder you can write to",
    errno.EPERM: "permission denied: choose a folder you can write to",
    errno.EROFS: "the file system is read-only: choose a writable folder",
    errno.EISDIR: "is a folder: give a file name",
    errno.ENOTDIR: "part of the path is a file, not a folder: choose another path",
    errno.EEXIST: "a file is in the way of a folder the output needs: choose another path",
    errno.ENOENT: "no such file or folder",
    errno.ENAMETOOLONG: "the name is too long: choose a shorter path",
}


def os_problem(exc: OSError) -> str:
    """What an operating-system refusal means for the user, and what to do."""
    return _OS_PROBLEMS.get(exc.errno or 0, exc.strerror or str(exc))


REPORT_MIN_WIDTH = 132
"""Columns a report is laid out in when it is piped or captured (rich would assume 80 and wrap every cell)."""


def report_console(as_json: bool) -> Console:
    """The console for a command's tables and lines: stdout, or stderr with ``--json``, which keeps
    stdout to the one JSON object a script reads."""
    console = Console(stderr=as_json)
    if not console.is_terminal:
        console = Console(stderr=as_json, width=max(console.width, REPORT_MIN_WIDTH))
    return console


def print_json(obj: object) -> None:
    """Write ``obj`` to stdout as one JSON line (the only stdout a ``--json`` run writes)."""
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def prepare_output_folder(folder: Path) -> None:
    """Create ``folder`` (and its parents) and prove a file can be written in it; OSError otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=folder):
        pass


def prepare_output_file(path: Path) -> None:
    """Make sure ``path`` can be written: its folder exists and is writable, and it is not a folder."""
    if path.is_dir():
        raise IsADirectoryError(21, "Is a directory", str(path))
    prepare_output_folder(path.parent)
