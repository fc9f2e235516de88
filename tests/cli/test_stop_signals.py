"""The stop signals as a request: what a headless command reports and exits with."""

from __future__ import annotations

import os
import signal

import pytest

from harps.cli.stop_signals import StopRequest, stop_on_signals


def test_a_stop_signal_sets_the_event_and_the_handlers_come_back() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with stop_on_signals() as request:
        assert not request.event.is_set()
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGHUP)
        assert request.event.is_set()
    assert request.received == [signal.SIGTERM, signal.SIGHUP]
    assert request.signum == signal.SIGTERM
    assert request.exit_code() == 128 + signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before


def test_the_report_says_whether_the_signal_stopped_the_trial() -> None:
    request = StopRequest(received=[signal.SIGHUP])
    assert request.report("harps sim", "stopped") == "harps sim: SIGHUP received: trial stopped, log finished"
    late = request.report("harps script", "capture")
    assert late == "harps script: SIGHUP received after the trial ended (capture): log finished"


def test_no_signal_has_no_exit_code() -> None:
    with pytest.raises(ValueError, match="no stop signal"):
        StopRequest().exit_code()
