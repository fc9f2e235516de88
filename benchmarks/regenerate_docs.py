"""Regenerate every figure the docs show from what the tools write; no figure is typed by hand.

``python -m benchmarks.regenerate_docs`` (fast, deterministic) fills every output block of the README
and the docs pages by running its command (a ``<!-- output of: COMMAND -->`` line before a
```` ```text ```` block), and renders ``docs/results/index.md`` and ``docs/benchmarks.md`` from the
study and benchmark records kept under ``docs/results/data/`` and ``docs/benchmarks/data/``.
Re-running it on an unchanged checkout changes nothing but the dates it stamps.

``--study NAME`` (repeatable) first plays that study (``harps study NAME --json``) and keeps its
record, its ``report.md`` (as ``docs/results/NAME.md``) and its plots; ``--bench PROBLEM``
(repeatable) runs ``harps bench --problem PROBLEM --json`` and keeps its record. Both take minutes.
"""

from __future__ import annotations

import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harps.cli.arguments import OneLineParser
from harps.core.provenance import checkout_commit

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
RESULTS_DATA = RESULTS / "data"
BENCH_DATA = DOCS / "benchmarks" / "data"
STUDY_OUT = ROOT / "logs" / "docs-studies"
PAGES_WITH_EXAMPLES = ("README.md", "docs")

OUTPUT_MARK = re.compile(r"<!-- output of: (?P<command>.+?) -->\n```text\n(?P<body>.*?)```", re.S)
"""An output block: the command on the comment line, its output inside the text fence."""

COLUMNS = "100"
"""The terminal width the commands are run at, so tables wrap the same on every machine."""

BENCH_SETTINGS: dict[str, list[str]] = {
    "tiger": ["--sims", "1000", "--episodes", "20"],
    "rocksample": ["--sims", "1000", "--episodes", "5"],
    "harps": ["--sims", "2000", "--episodes", "3"],
}
"""The arguments each benchmark record is made with (the page says them)."""


@dataclass(frozen=True)
class OutputBlock:
    """One output block of a page: the command and the text it shows."""

    page: Path
    command: str
    shown: str


def example_pages(root: Path = ROOT) -> list[Path]:
    """The README and every docs page, in a fixed order."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def output_blocks(page: Path) -> list[OutputBlock]:
    """The output blocks of ``page`` in the order they appear."""
    return [OutputBlock(page, m["command"], m["body"]) for m in OUTPUT_MARK.finditer(page.read_text())]


def command_env() -> dict[str, str]:
    """The environment the commands run in: a fixed width, no colour, this interpreter's ``harps``."""
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "CLICOLOR_FORCE")}
    env.update(COLUMNS=COLUMNS, NO_COLOR="1", TERM="dumb")
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def normalise(text: str, folder: Path) -> str:
    """What a command printed, as a page shows it: the run's folder named ``.``, no trailing blanks."""
    text = text.replace(str(folder) + os.sep, "").replace(str(folder), ".")
    return "\n".join(line.rstrip() for line in text.splitlines()).strip("\n") + "\n"


def run_command(command: str, folder: Path) -> str:
    """Run ``command`` in ``folder`` (with the repository's ``examples/`` beside it); its stdout, normalised.
    A command that fails raises, so a broken example never reaches a page."""
    examples = folder / "examples"
    if not examples.exists():
        examples.symlink_to(ROOT / "examples")
    proc = subprocess.run(
        command, shell=True, cwd=folder, env=command_env(), capture_output=True, text=True, timeout=600
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{command!r} exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    return normalise(proc.stdout, folder)


def page_outputs(page: Path) -> Iterator[tuple[OutputBlock, str]]:
    """Each output block of ``page`` with what its command prints now (the page's commands run in
    order in one fresh folder, so a later one can read an earlier one's file)."""
    blocks = output_blocks(page)
    if not blocks:
        return
    with tempfile.TemporaryDirectory(prefix="harps-docs-") as tmp:
        for block in blocks:
            yield block, run_command(block.command, Path(tmp))


def refresh_outputs(page: Path) -> bool:
    """Rewrite ``page``'s output blocks with what their commands print; whether it changed."""
    text = page.read_text()
    outputs = iter([fresh for _block, fresh in page_outputs(page)])
    new = OUTPUT_MARK.sub(lambda m: f"<!-- output of: {m['command']} -->\n```text\n{next(outputs)}```", text)
    if new != text:
        page.write_text(new)
    return new != text


def _stamp() -> str:
    found = checkout_commit(ROOT)
    commit = found[0][:12] if found else "unknown"
    return f"Generated by `python -m benchmarks.regenerate_docs` at commit {commit} on {datetime.date.today()}."


def _software(record: dict[str, Any]) -> str:
    software = record.get("software") or {}
    commit = str(software.get("harps_commit") or "unknown")
    state = software.get("harps_tree")
    return f"{commit[:12]}{'' if state in (None, 'clean') else f' ({state})'}"


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _p(value: object) -> str:
    return "-" if value is None else f"{float(value):.2g}"  # type: ignore[arg-type]


def render_results_index(data: Path = RESULTS_DATA) -> str:
    """``docs/results/index.md``: one row per kept study record, its headline arms and tests."""
    lines = [
        "# Results",
        "",
        _stamp(),
        "",
        "Every study's page is its own `report.md`, as `harps study NAME` wrote it; this index is",
        "rendered from the `--json` record of each run, kept in `docs/results/data/`. Each study compares",
        "its arms over the same seeds (paired); baseline arms (random walk, belief heuristic, clairvoyant",
        "bound) stand beside the robot's where the study has them.",
        "",
    ]
    records = sorted(data.glob("*.json")) if data.is_dir() else []
    if not records:
        return "\n".join([*lines, "No study has been run for the docs yet.", ""])
    from harps.core.studies.catalogue import STUDIES

    kept = {json.loads(p.read_text())["study"] for p in records}
    missing = [name for name in STUDIES if name not in kept]
    if missing:
        lines += [f"Not yet played for these pages: {', '.join(missing)} (`--study NAME` plays one).", ""]
    lines += ["| study | trials per arm | first seed | software | page |", "|---|---|---|---|---|"]
    for path in records:
        record = json.loads(path.read_text())
        name = record["study"]
        lines.append(
            f"| {name} | {record.get('trials_per_arm', '-')} | {record.get('first_seed', '-')} | "
            f"{_software(record)} | [{name}]({name}.md) |"
        )
    for path in records:
        record = json.loads(path.read_text())
        lines += ["", f"## {record['study']}", "", "| arm | trials | captured | capture rate | 95% interval |"]
        lines.append("|---|---|---|---|---|")
        for arm in record["arms"]:
            lines.append(
                f"| {arm['arm']} | {arm['trials']} | {arm['captured']} | {_fmt(arm['capture_rate'])} | "
                f"{_fmt(arm['ci_low'])} to {_fmt(arm['ci_high'])} |"
            )
        if record.get("comparisons"):
            lines += ["", "| arm | control | only arm | only control | McNemar p |", "|---|---|---|---|---|"]
            for c in record["comparisons"]:
                lines.append(f"| {c['arm']} | {c['control']} | {c['arm_only']} | {c['control_only']} | {_p(c['p'])} |")
        baselines = record.get("baselines")
        if baselines and baselines.get("gap_closure") is not None:
            lo, hi = baselines["gap_closure_ci"]
            lines += [
                "",
                f"The robot alone closes {_fmt(baselines['gap_closure'])} (95% interval {_fmt(lo)} to {_fmt(hi)}) "
                f"of the gap from the random walk to the clairvoyant bound over {baselines['trials']} seeds.",
            ]
    return "\n".join(lines) + "\n"


def render_benchmarks(data: Path = BENCH_DATA) -> str:
    """``docs/benchmarks.md``: the kept ``harps bench`` records, one row per problem."""
    lines = [
        "# Benchmarks",
        "",
        _stamp(),
        "",
        "Rendered from the `harps bench --json` records kept in `docs/benchmarks/data/`, each made on this",
        "project's 2-core machine with the arguments shown. Speed is measured here and by the scripts in",
        "`benchmarks/`, never by timed unit tests.",
        "",
    ]
    records = sorted(data.glob("*.json")) if data.is_dir() else []
    if not records:
        return "\n".join([*lines, "No benchmark has been run for the docs yet.", ""])
    lines += [
        "| problem | arguments | episodes | sims/s | model steps/s | median planning step (ms) | "
        "mean belief update (ms) | mean discounted return | JIT warm-up (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for path in records:
        r = json.loads(path.read_text())
        sem = "" if r.get("return_sem") is None else f" ± {r['return_sem']:.2f}"
        lines.append(
            f"| {r['problem']} | `{' '.join(r.get('arguments', []))}` | {r['episodes']} | {r['sims_per_s']:,.0f} | "
            f"{r['steps_per_s']:,.0f} | {r['decision_ms_median']:.2f} | {r['update_ms_mean']:.3f} | "
            f"{r['return_mean']:.2f}{sem} | {r['warmup_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def _last_json_line(text: str) -> dict[str, Any]:
    lines = [line for line in text.splitlines() if line.startswith("{")]
    if not lines:
        raise RuntimeError("the command printed no JSON line")
    result: dict[str, Any] = json.loads(lines[-1])
    return result


def run_study(name: str, first_seed: int | None = None) -> None:
    """Play study ``name`` and keep its record, its report page and its plots."""
    from harps.core.studies.catalogue import EVALUATION_FIRST_SEED

    out = STUDY_OUT
    first_seed = EVALUATION_FIRST_SEED if first_seed is None else first_seed
    command = [sys.executable, "-m", "harps", "study", name, "--out", str(out.relative_to(ROOT))]
    command += ["--seed", str(first_seed), "--json"]
    proc = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"harps study {name} exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    record = _last_json_line(proc.stdout)
    record["first_seed"] = first_seed
    folder = out / name
    record.pop("out", None)
    record.pop("report", None)
    for timing in ("elapsed_s", "trials_per_hour", "ran", "resumed"):
        record.pop(timing, None)
    RESULTS_DATA.mkdir(parents=True, exist_ok=True)
    (RESULTS_DATA / f"{name}.json").write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    images = RESULTS / name
    shutil.rmtree(images, ignore_errors=True)
    images.mkdir(parents=True)
    report = (folder / "report.md").read_text()
    for png in folder.glob("*.png"):
        shutil.copy2(png, images / png.name)
        report = report.replace(f"]({png.name})", f"]({name}/{png.name})")
    (RESULTS / f"{name}.md").write_text(report)


def run_bench(problem: str) -> None:
    """Run ``harps bench`` on ``problem`` and keep its record."""
    arguments = ["--problem", problem, *BENCH_SETTINGS[problem]]
    command = [sys.executable, "-m", "harps", "bench", *arguments, "--json"]
    proc = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"harps bench --problem {problem} exited {proc.returncode}: {proc.stderr[-2000:]}")
    record = _last_json_line(proc.stdout)
    record["arguments"] = arguments
    BENCH_DATA.mkdir(parents=True, exist_ok=True)
    (BENCH_DATA / f"{problem}.json").write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    """Run what was asked, then refresh every generated page and output block."""
    parser = OneLineParser(prog="python -m benchmarks.regenerate_docs", description=__doc__.split("\n")[0])
    parser.add_argument("--study", action="append", default=[], metavar="NAME", help="play this study first")
    parser.add_argument("--seed", type=int, default=None, help="first seed of the studies played")
    parser.add_argument(
        "--bench", action="append", default=[], choices=sorted(BENCH_SETTINGS), help="run this benchmark first"
    )
    args = parser.parse_args(argv)
    for name in args.study:
        print(f"playing harps study {name} ...", file=sys.stderr)
        run_study(name, args.seed)
    for problem in args.bench:
        print(f"running harps bench --problem {problem} ...", file=sys.stderr)
        run_bench(problem)
    (RESULTS / "index.md").write_text(render_results_index())
    (DOCS / "benchmarks.md").write_text(render_benchmarks())
    for page in example_pages():
        if refresh_outputs(page):
            print(f"updated {page.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
