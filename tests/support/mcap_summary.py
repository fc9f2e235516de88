"""The summary section of an MCAP file, for tests that inspect channels and chunks."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap.summary import Summary


def summary_of(path: str | Path) -> Summary:
    """The summary of a finished MCAP file (AssertionError if it has none)."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None, f"{path} has no summary section"
    return summary
