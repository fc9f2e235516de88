"""The one error root of HARPS and the errors the core raises on purpose.

Everything HARPS raises because of its input (a setting out of range, a file that cannot be
used, a sketch or statement it refuses, an operator action the mission does not allow, a
decision that cannot be made) is a :class:`HarpsError`, and its message says what was wrong
and what to do instead. The front ends catch ``HarpsError`` and show the message; any other
exception is a bug and is reported as one. The analysis and the console add their own
subclasses (:mod:`harps.analysis.session_log`, :mod:`harps.console.commands`, ...).
"""

from __future__ import annotations


class HarpsError(Exception):
    """Root of every error HARPS raises on purpose; the message is meant for the user."""


class SettingError(HarpsError):
    """A setting (a configuration field, a budget, a probability) outside what it allows."""


class ConfigError(HarpsError):
    """A configuration file that cannot be used. ``str()`` is ``"<file>: <key>: <what was expected>"``."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        self.message = message
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


class BeliefError(HarpsError):
    """A belief that cannot be used: no particles, wrong shape, or invalid weights."""


class NoDecisionError(HarpsError):
    """The planner could not choose an action; the message says why."""


class NoLegalActionError(NoDecisionError):
    """No root particle has a legal action (every sampled state is a dead end)."""


class SearchCancelledError(NoDecisionError):
    """The cancel event was set before a single simulation finished."""


class NoSimulationError(NoDecisionError):
    """The budget (simulations or deadline) ended before a single simulation finished."""


class SketchError(HarpsError):
    """A sketch or label the codebook refuses; the message says what to do instead."""


class GeometryError(SketchError):
    """Points that do not make a usable polygon; the message says what to do instead."""


class StatementError(HarpsError):
    """Text that is not a valid statement; the message says what was expected."""


class SessionError(HarpsError):
    """Operator input the mission cannot take now (the mode forbids it, nothing is pending, ...)."""
