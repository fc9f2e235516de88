"""A call's outcome as a value, for fuzz loops where each input may either work or be refused.

``pytest.raises`` fits a call that must raise; a fuzz input may legitimately go either way, so the
loop takes the outcome first and asserts on the refusal outside any ``except`` block (where a
failing assertion would be reported as raised while handling the refusal)."""

from __future__ import annotations

from collections.abc import Callable
from typing import ParamSpec, TypeVar

P = ParamSpec("P")
T = TypeVar("T")
E = TypeVar("E", bound=BaseException)


def returned_or_raised(kind: type[E], call: Callable[P, T], *args: P.args, **kwargs: P.kwargs) -> T | E:
    """What ``call(*args, **kwargs)`` returns, or the ``kind`` exception it raised; any other
    exception propagates."""
    try:
        return call(*args, **kwargs)
    except kind as exc:
        return exc
