"""``harps replay SESSION.mcap``: a logged session played back in the console's layout, read-only."""

from __future__ import annotations

import argparse
from pathlib import Path

from harps.cli.arguments import UsageError
from harps.cli.options import clock_speed
from harps.core.domain.scenario import load_scenario
from harps.core.errors import HarpsError

NAME = "replay"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps replay`` and its options."""
    replay = sub.add_parser(NAME, help="play back a logged session")
    replay.add_argument("session", metavar="SESSION.mcap")
    replay.add_argument("--speed", type=clock_speed, default=1.0, help="playback speed (default 1)")
    replay.add_argument("--scenario", metavar="PATH", help="the scenario, when the log's own cannot be found")


def run(args: argparse.Namespace) -> int:
    """``harps replay SESSION.mcap``."""
    path = Path(args.session)
    if not path.exists():
        raise UsageError(f"harps replay: {path}: no such file; give a session log (.mcap)")
    scenario = None
    if args.scenario:
        try:
            scenario = load_scenario(args.scenario)
        except (HarpsError, OSError) as exc:
            raise UsageError(f"harps replay: --scenario: {exc}") from None
    from harps.analysis.session_log import SessionLogError
    from harps.replay.app import create_replay

    try:
        app = create_replay(path, speed=args.speed, scenario=scenario)
    except SessionLogError as exc:
        raise UsageError(f"harps replay: {exc}") from None
    app.run()
    return 0
