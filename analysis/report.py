"""Session logs (files or folders) to a metrics table, ``trials.csv`` and per-trial plots, and the
tables ``harps analyze`` prints (the command itself is ``harps.cli.analyze_command``).

Output goes where ``--out`` says and nowhere else: writing next to the inputs by default would
litter the log folders a study or a console session fills (and fail on read-only copies), so
without ``--out`` the table is only printed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd
from rich.table import Table
from rich.text import Text

from harps.analysis.metrics import COLUMNS, outcome, summary, trial_metrics, typed_table
from harps.analysis.mode_table import CONTROL, mode_table, wants_mode_table
from harps.analysis.session_log import SessionLogError, load_session
from harps.core.errors import HarpsError
from harps.core.printable import visible

TABLE_FILE = "trials.csv"
TIMES_FILE = "times.png"
"""Kaplan-Meier curves of the times to capture, beside ``trials.csv``."""
MODES_FILE = "modes.csv"
TABLE_COLUMNS: tuple[str, ...] = (*COLUMNS, "error")


class AnalyzeInputError(HarpsError):
    """A mistake in what ``analyze`` was given (no such path, no logs, an unusable output folder)."""


def _natural_key(path: Path) -> list[object]:
    """Sort seed2 before seed10: digit runs compare as numbers."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(path))]


def session_files(paths: Iterable[str | Path]) -> list[Path]:
    """The ``.mcap`` files under ``paths``: folders searched recursively (sorted), files taken as given,
    each file once, in the order given. :class:`AnalyzeInputError` for a missing path or no file at all."""
    found: list[Path] = []
    seen: set[Path] = set()
    given = [Path(p) for p in paths]
    for path in given:
        if path.is_dir():
            candidates = sorted((p for p in path.rglob("*.mcap") if p.is_file()), key=_natural_key)
        elif path.exists():
            candidates = [path]  # a file given by name is read whatever its suffix; a wrong one is an error row
        else:
            raise AnalyzeInputError(f"{path}: no such file or folder; give session logs (.mcap) or folders of them")
        for candidate in candidates:
            key = candidate.resolve()
            if key not in seen:
                seen.add(key)
                found.append(candidate)
    if not found:
        where = ", ".join(str(p) for p in given) or "(nothing given)"
        raise AnalyzeInputError(f"no .mcap session logs found in {where}; harps sessions write them to logs/")
    return found


def _output_dir(out_dir: Path | None) -> Path | None:
    if out_dir is None:
        return None
    if out_dir.exists() and not out_dir.is_dir():
        raise AnalyzeInputError(f"--out {out_dir}: is a file; give a folder for trials.csv and the plots")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalyzeInputError(f"--out {out_dir}: cannot create the folder ({exc.strerror})") from exc
    return out_dir


def _unique_stem(stem: str, used: set[str]) -> str:
    """``stem``, or ``stem-2``, ``stem-3``... when logs in different folders share a name."""
    name, k = stem, 1
    while name in used:
        k += 1
        name = f"{stem}-{k}"
    used.add(name)
    return name


def analyze(paths: list[str | Path], out_dir: Path | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Metrics of every session log under ``paths`` (see :func:`session_files`) and their summary.

    A file that cannot be read becomes a row with its ``error`` (the other metrics NaN) rather than
    stopping the rest. With ``out_dir``, writes ``trials.csv``, ``times.png`` (Kaplan-Meier curves
    of the times to capture, per study arm) and, per readable trial, ``<session>-trajectory.png``
    and ``<session>-belief.png`` there (a study trial's session is ``<arm>/seed<k>``, its plots
    ``<arm>-seed<k>-...``). :class:`AnalyzeInputError` for
    a missing path, no log at all, or an output folder that cannot be made.
    """
    files = session_files(paths)
    out = _output_dir(Path(out_dir) if out_dir is not None else None)
    maps: dict[str, Any] = {}  # scenario name -> loaded scenario, so a study's trials load it once
    used: set[str] = set()
    rows: list[dict[str, Any]] = []
    refused = 0
    for file in files:
        name = session_name(file)
        try:
            frames = load_session(file)
            metrics = trial_metrics(frames)
        except SessionLogError as exc:
            rows.append({"session": name, "file": str(file), "error": str(exc)})
            refused += 1
            continue
        except (KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
            # A readable file whose messages lack what the metrics need (another harps version's
            # log, a hand-edited one): one bad file must not stop a study's worth of analysis.
            rows.append(
                {
                    "session": name,
                    "file": str(file),
                    "error": f"{file}: read, but its metrics cannot be computed ({type(exc).__name__}: {exc}); "
                    "was it written by another version of harps?",
                }
            )
            continue
        rows.append({**metrics, "session": name, "error": None})
        if out is not None:
            _plot(frames, out, _unique_stem(name.replace("/", "-"), used), maps)
    table = typed_table(pd.DataFrame(rows, columns=list(TABLE_COLUMNS)))
    if out is not None:
        table.to_csv(out / TABLE_FILE, index=False)
        _plot_times(table, out / TIMES_FILE)
        if wants_mode_table(table):
            mode_table(table).to_csv(out / MODES_FILE, index=False)
    return table, {**summary(table), "refused": refused}


_STUDY_TRIAL = re.compile(r"seed\d+")


def session_name(file: Path) -> str:
    """How a log is named in the table: its file name, or ``<arm>/seed<k>`` for a study's trial
    (``harps study`` names every arm's trials ``seed<k>``, so the name alone repeats across arms)."""
    return f"{file.parent.name}/{file.stem}" if _STUDY_TRIAL.fullmatch(file.stem) else file.stem


def _plot_times(table: pd.DataFrame, path: Path) -> None:
    """Kaplan-Meier curves of the readable trials' times to capture: one per study arm, or one in all."""
    from harps.analysis.plots import plot_capture_times

    good = table[table["error"].isna()]
    if not len(good):
        return
    groups = good["session"].str.rpartition("/")[0].replace("", "all trials")
    plot_capture_times(good, groups, path, "harps analyze: time to capture")


def _plot(frames: dict[str, pd.DataFrame], out: Path, stem: str, maps: dict[str, Any]) -> None:
    """Both PNGs of one trial (imported here: matplotlib takes half a second to import, and only plots need it)."""
    from harps.analysis.plots import load_map, plot_belief_spread, plot_trajectory

    name = str(frames["session"]["scenario"].iloc[0])
    if name not in maps:
        maps[name] = load_map(frames)[0]
    plot_trajectory(frames, maps[name], out / f"{stem}-trajectory.png")
    plot_belief_spread(frames, out / f"{stem}-belief.png")


def plain(value: Any) -> Any:
    """A table value as JSON: NaN and <NA> as null, numpy scalars as Python numbers."""
    if value is None or value is pd.NA:
        return None
    if hasattr(value, "item"):  # numpy scalar
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def rows_as_json(table: pd.DataFrame) -> list[dict[str, Any]]:
    """The table's rows as JSON-ready dicts (NaN -> None)."""
    return [{k: plain(v) for k, v in row.items()} for row in table.to_dict(orient="records")]


def _number(value: Any, digits: int = 2) -> str:
    """A cell: "-" for a missing value, floats to ``digits`` places, anything else as text."""
    value = plain(value)
    if value is None:
        return "-"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _cell(value: Any) -> Text:
    """A table cell from the logs (a session name, a mode, a planner): literal, controls made visible."""
    return Text(visible(str(value)))


def render_table(table: pd.DataFrame, stats: dict[str, Any]) -> Table:
    """The rich table: one row per trial, cut trials in yellow with [cut], unreadable files in red."""
    view = Table(title="harps analyze", title_style="bold")
    for name, justify in (
        ("session", "left"),
        ("outcome", "left"),
        ("mode", "left"),
        ("planner", "left"),
        ("dec", "right"),
        ("q", "right"),
        ("ans", "right"),
        ("avail", "right"),
        ("stmt", "right"),
        ("sk", "right"),
        ("softmax", "right"),
        ("compass", "right"),
        ("ok", "center"),
    ):
        # A narrow terminal folds the session name onto more lines rather than cutting it: two
        # console sessions differ only in their time stamps, at the name's end.
        view.add_column(name, justify=justify, overflow="fold" if name == "session" else "ellipsis")  # type: ignore[arg-type]
    for row in table.to_dict(orient="records"):
        if plain(row["error"]) is not None:
            view.add_row(_cell(row["session"]), Text("unreadable (see below)"), style="red")
            continue
        ok = {True: "yes", False: "NO"}.get(plain(row["consistent"]), "-")
        cells = [
            str(row["session"]),
            outcome(row),
            _number(row["mode"]),
            _number(row["planner"] if row.get("policy") in (None, "pomcp") else row["policy"]),  # a baseline's name
            _number(row["decisions"]),
            _number(row["questions"]),
            _number(row["answers"]),
            _number(row["availability"]),
            _number(row["statements"]),
            _number(row["sketches"]),
            _number(row["softmax_accuracy"]),
            _number(row["compass_accuracy"]),
            ok,
        ]
        view.add_row(*(_cell(c) for c in cells), style="yellow" if row["cut"] else None)
    rate = _number(stats["capture_rate"])
    mean = _number(stats["mean_time_to_capture_s"], 0)
    view.caption = (
        f"{stats['n']} trials, {stats['captured']} captured (rate {rate}, mean time to capture {mean} s), "
        f"{stats['cut']} cut, {stats['errors']} unreadable{_sightings(stats)}"
    )
    return view


def _sightings(stats: dict[str, Any]) -> str:
    """The caption's second line: how many targets were seen, and lost afterwards ("" when none was)."""
    if not stats["sighted"]:
        return ""
    median = _number(stats["median_first_sighting_s"], 0)
    return (
        f"\nthe target was seen in {stats['sighted']} (first at a median {median} s), "
        f"and lost after it in {stats['lost_after_sighting']}"
    )


def _pm(mean: Any, spread: Any, digits: int) -> str:
    mean, spread = plain(mean), plain(spread)
    if mean is None:
        return "N/A"
    return f"{mean:.{digits}f}" + ("" if spread is None else f" ± {spread:.{digits}f}")


def _p(value: Any, mode: str) -> str:
    if mode == CONTROL:
        return "control"
    value = plain(value)
    return "-" if value is None else (f"{value:.2g}" if value >= 1e-4 else f"{value:.1e}")


def render_modes(modes: pd.DataFrame) -> Table:
    """The paper's Table III: one column per mode."""
    view = Table(title="by mode (the paper's Table III)", title_style="bold")
    view.add_column("", justify="left")
    for mode in modes["mode"]:
        view.add_column(_cell(mode), justify="right")
    rows = modes.to_dict(orient="records")
    lines = [
        ("sessions", [str(r["n"]) + (f" (+{r['cut']} cut, left out)" if r["cut"] else "") for r in rows]),
        ("TTC (s), mean ± sd", [_pm(r["ttc_mean_s"], r["ttc_sd_s"], 0) for r in rows]),
        ("capture rate", [f"{r['capture_rate']:.1%} ({r['captured']}/{r['n']})" for r in rows]),
        ("95% interval", [f"{r['ci_low']:.2f}-{r['ci_high']:.2f}" for r in rows]),
        ("workload (RTLX), mean ± s.e.", [_pm(r["rtlx_mean"], r["rtlx_se"], 1) for r in rows]),
        ("trust (MDMT), mean ± s.e.", [_pm(r["trust_mean"], r["trust_se"], 1) for r in rows]),
        ("p capture vs robot (binomial)", [_p(r["p_binomial_vs_robot"], r["mode"]) for r in rows]),
        ("p capture vs robot (Fisher)", [_p(r["p_fisher_vs_robot"], r["mode"]) for r in rows]),
        ("p TTC vs robot (Mann-Whitney)", [_p(r["p_ttc_vs_robot"], r["mode"]) for r in rows]),
    ]
    for name, cells in lines:
        view.add_row(Text(name), *(_cell(c) for c in cells))
    return view
