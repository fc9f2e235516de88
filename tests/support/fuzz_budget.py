"""How many inputs the fuzz tests try: a fast default, and ``HARPS_FUZZ_EXAMPLES`` for a long run."""

from __future__ import annotations

import os


def examples(default: int) -> int:
    """``HARPS_FUZZ_EXAMPLES`` when set (the long run: e.g. 100000), else ``default``."""
    value = os.environ.get("HARPS_FUZZ_EXAMPLES")
    return int(value) if value else default
