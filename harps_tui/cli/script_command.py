"""``harps script SCRIPT``: a keyboard-driven trial from a text script, run headless on the real
console (the script's format: :mod:`harps.console.script`). SIGTERM and SIGHUP end the trial as
"stopped" and finish the log; the exit code is then 128 + the signal's number."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rich.console import Console

from harps.cli.arguments import UsageError, non_negative_int
from harps.cli.output import prepare_output_file
from harps.cli.sim_command import print_summary
from harps.cli.stop_signals import stop_on_signals
from harps.core.errors import ConfigError, HarpsError

NAME = "script"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps script`` and its options."""
    script = sub.add_parser(NAME, help="a keyboard-driven trial from a script, headless")
    script.add_argument("script", metavar="SCRIPT", help="the script file (format: docs/scripted-trials.md, examples/)")
    script.add_argument("--out", metavar="FILE.mcap", help="log file (default logs/script-<name>-seed<N>.mcap)")
    script.add_argument(
        "--seed", type=non_negative_int, default=None, help="session seed (default: the script's, else 0)"
    )
    script.add_argument("--json", action="store_true", help="print the summary as one JSON line")


def default_script_log(script_path: str, seed: int) -> Path:
    """``logs/script-<script name>-seed<N>.mcap``: the same script and seed, the same file."""
    return Path("logs") / f"script-{Path(script_path).stem}-seed{seed}.mcap"


def run(args: argparse.Namespace) -> int:
    """Run the script; print the same figures as ``harps sim``; the exit code."""
    summary, code = run_script(args)
    print_summary(f"harps script {args.script}", summary, args.json)
    return code


def run_script(args: argparse.Namespace) -> tuple[dict[str, Any], int]:
    """Run ``args.script``; (summary, exit code). Bad input raises :class:`UsageError`."""
    from harps.console.script import ScriptError, parse_script, play_script
    from harps.core.domain.config import read_text_file
    from harps.core.mission.session import SessionConfig
    from harps.core.mission.trial import TrialSpec

    try:
        text = read_text_file(args.script, "script file")
    except ConfigError as exc:
        raise UsageError(f"harps script: {exc}") from None
    try:
        script = parse_script(text, args.script)
    except ScriptError as exc:
        raise UsageError(f"harps script: {args.script}: {exc}") from None
    seed = args.seed if args.seed is not None else (script.seed if script.seed is not None else 0)
    try:
        spec = TrialSpec(seed=seed, session=SessionConfig(mode=script.mode, human="operator"))
        scenario = spec.load()
    except (HarpsError, OSError) as exc:
        raise UsageError(f"harps script: {args.script}: {exc}") from None
    path = Path(args.out) if args.out else default_script_log(args.script, seed)
    if path.suffix != ".mcap":
        raise UsageError(f"harps script: --out {path}: the log file name must end in .mcap")
    prepare_output_file(path)
    with stop_on_signals() as request:  # from the log's creation on: a stop finishes it
        try:
            summary = play_script(script, scenario, spec, path, request.event)
        except ScriptError as exc:
            raise UsageError(f"harps script: {args.script}: {exc}") from None
    if request.signum is not None:
        Console(stderr=True).print(request.report("harps script", summary["reason"]))
        return summary, request.exit_code()
    return summary, 0
