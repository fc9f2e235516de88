"""Where the repository is, for tests that read its files (examples, docs, schemas)."""

from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[2]
"""The checkout's top folder."""
