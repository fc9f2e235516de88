"""SIGTERM and SIGHUP as a request to stop: a headless command ends its trial as "stopped" and
finishes its log, where Python's default would kill the process with the log cut mid-chunk."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""The signals that stop a trial: a job scheduler's stop and a dropped SSH session."""


@dataclass
class StopRequest:
    """Whether a stop signal came; ``event`` is what a running trial watches."""

    event: threading.Event = field(default_factory=threading.Event)
    """Set by the first stop signal."""
    received: list[int] = field(default_factory=list)
    """Every stop signal received, in order."""

    @property
    def signum(self) -> int | None:
        """The first stop signal received, or None."""
        return self.received[0] if self.received else None

    def exit_code(self) -> int:
        """128 + the first signal's number, the shell's convention for a process a signal ended."""
        if self.signum is None:
            raise ValueError("no stop signal was received")
        return 128 + self.signum

    def report(self, command: str, reason: str | None) -> str:
        """The line a command prints once it has finished its log, the trial having ended for
        ``reason`` (the summary's: "stopped" when the signal stopped it; a signal can also arrive
        after a capture or a timeout, while the command finishes)."""
        name = signal.Signals(self.signum).name if self.signum is not None else "no signal"
        if reason == "stopped":
            return f"{command}: {name} received: trial stopped, log finished"
        return f"{command}: {name} received after the trial ended ({reason}): log finished"


@contextlib.contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """Within the block, a stop signal sets the request's event instead of ending the process;
    the previous handlers come back after it. Main thread only (Python delivers signals there)."""
    request = StopRequest()

    def on_signal(signum: int, _frame: object) -> None:
        # A second signal can run inside this handler: one arriving inside set() must not call it
        # again (it would wait on the event's lock), and one arriving before the append still sets.
        first = not request.received
        request.received.append(signum)
        if first:
            request.event.set()

    previous = {s: signal.signal(s, on_signal) for s in STOP_SIGNALS}
    try:
        yield request
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
