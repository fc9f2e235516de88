"""``harps analyze``: the metrics of session logs printed as a table (and one JSON object with
``--json``), ``trials.csv`` and the plots written with ``--out``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.text import Text

from harps.cli.arguments import EXIT_FAILURE, EXIT_OK, EXIT_USAGE
from harps.cli.output import print_json, report_console
from harps.core.printable import visible

NAME = "analyze"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``harps analyze`` and its options."""
    analyze = sub.add_parser(NAME, help="metrics and plots from session logs")
    analyze.add_argument("paths", nargs="+", metavar="FILE_OR_DIR")
    analyze.add_argument("--out", metavar="DIR", help="folder for the table and the plots (default: none written)")
    analyze.add_argument("--json", action="store_true", help="print the figures as one JSON line")


def run(args: argparse.Namespace) -> int:
    """``harps analyze FILES_OR_DIRS [--out DIR] [--json]``: print the table (and the JSON line), write the files.

    Exit code 2 for a usage mistake (no such path, no logs found, a bad ``--out``) or a file that is
    not a session log HARPS wrote (foreign, ill-typed, empty: refused in one line; the rest are
    still analysed and printed), 1 when a log was read but its metrics could not be computed,
    else 0.
    """
    from harps.analysis.mode_table import mode_table, wants_mode_table
    from harps.analysis.report import (
        TABLE_FILE,
        AnalyzeInputError,
        analyze,
        plain,
        render_modes,
        render_table,
        rows_as_json,
    )

    err = sys.stderr
    try:
        table, stats = analyze(list(args.paths), Path(args.out) if args.out else None)
    except AnalyzeInputError as exc:
        err.write(f"harps analyze: {visible(str(exc), lines=True)}\n")
        return EXIT_USAGE
    console = report_console(args.json)
    console.print(render_table(table, stats))
    modes = mode_table(table) if wants_mode_table(table) else None
    if modes is not None:
        console.print(render_modes(modes))
    for message in table["error"].dropna():
        err.write(f"harps analyze: {visible(str(message), lines=True)}\n")
    for file in table.loc[table["damaged"].fillna(False).astype(bool), "file"]:
        err.write(
            f"harps analyze: {visible(str(file))}: damaged (a CRC check failed or a message was garbled);"
            " its metrics cover what could be read\n"
        )
    if args.out:  # the folder's name is data: "[/]" in it is text, not markup
        console.print(Text(visible(f"wrote {Path(args.out) / TABLE_FILE} and the plots"), style="dim"))
    if args.json:
        line = {
            "trials": rows_as_json(table),
            "summary": {k: plain(v) for k, v in stats.items()},
            "modes": None if modes is None else rows_as_json(modes),
            "out": str(args.out) if args.out else None,
        }
        print_json(line)
    if stats["refused"]:
        return EXIT_USAGE
    return EXIT_FAILURE if stats["errors"] else EXIT_OK
