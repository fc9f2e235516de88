"""The ``harps`` entry point: the parser of every subcommand, and one exit code per outcome.

Exit codes: 0 success, 2 bad input (a message on stderr says what was wrong and what to do),
1 a failure of the run itself. With ``--json`` stdout is one JSON object on one line, and the
tables go to stderr. Each subcommand's module adds its own options (``add_parser``) and runs it
(``run``).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
from collections.abc import Callable, Sequence

from harps.cli import (
    analyze_command,
    bench_command,
    replay_command,
    script_command,
    sim_command,
    study_command,
    tui_command,
)
from harps.cli.arguments import EXIT_FAILURE, EXIT_USAGE, OneLineParser, UsageError
from harps.cli.output import os_problem
from harps.core.errors import HarpsError
from harps.core.printable import visible

SUBCOMMANDS = (tui_command, replay_command, script_command, sim_command, study_command, analyze_command, bench_command)
"""In the order ``harps --help`` lists them."""

COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {m.NAME: m.run for m in SUBCOMMANDS}
"""Each subcommand's name and the function that runs it."""


def _version() -> str:
    try:
        return importlib.metadata.version("harps")
    except importlib.metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand of the contract; the defaults shown are the configurations' own."""
    parser = OneLineParser(prog="harps", description="Human-assisted robotic search: planner, console, studies.")
    parser.add_argument("--version", action="version", version=f"harps {_version()}")
    sub = parser.add_subparsers(dest="command", parser_class=OneLineParser, metavar="COMMAND")
    parser.subcommands = sub.choices
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``harps`` and ``python -m harps``."""
    parser = build_parser()
    words = list(sys.argv[1:] if argv is None else argv)
    if not words or (words[0].startswith("-") and words[0] not in ("-h", "--help", "--version")):
        # plain ``harps [options]`` is the console; an option neither knows is the top level's to
        # name (``harps --verison``), as the user typed no command
        args, extra = parser.parse_known_args(["tui", *words])
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
    else:
        args = parser.parse_args(words)
    command = args.command
    handler = COMMANDS[command]
    try:
        return handler(args)
    except UsageError as exc:  # messages quote paths and names given: shown, never obeyed by the terminal
        sys.stderr.write(f"{visible(str(exc), lines=True)}\n")
        return EXIT_USAGE
    except HarpsError as exc:  # a refusal a subcommand did not word itself: still the user's input
        sys.stderr.write(f"harps {command}: {visible(str(exc), lines=True)}\n")
        return EXIT_USAGE
    except OSError as exc:  # an output the system refused: a full disk, a read-only folder, a path in the way
        given = getattr(args, "out", None) or getattr(args, "log_dir", None)
        where = str(given or exc.filename or "the output")
        detail = os_problem(exc)
        if exc.filename and str(exc.filename) != where:  # a folder on the way was refused: name it too
            detail = f"{exc.filename}: {detail}"
        sys.stderr.write(f"harps {command}: {visible(where)}: {visible(detail)}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"harps {command}: interrupted\n")
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
