"""Checking an output path before a command starts its work, so a folder it cannot write to is
refused in one line at once, not after a trial or a study has run (see ``harps.cli.os_problem``)."""

from __future__ import annotations

import tempfile
from pathlib import Path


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
