"""How fast a mission's simulated clock may run against the wall clock: the console's ``speed``
command, ``harps tui --speed`` and the replay viewer share the bound."""

MAX_SPEED = 64.0
"""Fastest clock: simulated seconds per wall second."""
