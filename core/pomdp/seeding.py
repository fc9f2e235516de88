"""Random streams: one SeedSequence per session spawns an independent generator per component.

Spawning (rather than seeding each component with seed + k) keeps the streams statistically
independent, and adding a new stream at the end of the list leaves the earlier ones unchanged.
"""

from __future__ import annotations

import numpy as np

from harps.core.errors import SettingError

STREAMS: tuple[str, ...] = ("world", "human", "filter", "planner", "target", "drone", "sensor")
"""The named streams of a session, in spawn order (never reorder: it would change every run).

The true world draws from four of them, so that what the robot does cannot change the target's
path: "world" picks the drone's start, "target" moves the target, "drone" draws each flight's
speed and "sensor" each reading's noise."""


def spawn_streams(seed: int, names: tuple[str, ...] = STREAMS) -> dict[str, np.random.Generator]:
    """One independent ``numpy.random.Generator`` per name, all derived from ``seed``."""
    if seed < 0:
        raise SettingError(f"seed must be a non-negative integer, got {seed}")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {name: np.random.default_rng(child) for name, child in zip(names, children, strict=False)}
