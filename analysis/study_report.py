"""A study's results: the per-trial table, capture rates per arm, tests, plots and a markdown report.

Input is what :func:`harps.core.studies.runner.run_tasks` returns (one dict per finished trial). Arms are
compared with the study's control trial by trial (McNemar, over the seeds both played), and the
paper's binomial test is reported beside it; ordered arms also get a trend test. Plots are
PNGs drawn with matplotlib's object API (no GUI backend): bars with Wilson intervals, a
true x assumed heatmap, or a curve, plus the times to capture per arm as Kaplan-Meier curves
(timed-out trials censored at their end, not dropped).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from harps.analysis.plots import plot_belief_errors, plot_capture_times
from harps.analysis.statistics import (
    Comparison,
    cochran_armitage,
    compare,
    gap_closure,
    mann_whitney,
    wilson_interval,
)
from harps.core.mission.trial import BELIEF_ERROR_EVERY_S
from harps.core.provenance import describe_software, software_versions
from harps.core.studies.catalogue import Study

TRIAL_COLUMNS = (
    "arm",
    "trial",
    "seed",
    "captured",
    "time_to_capture_s",
    "sighted",
    "first_sighting_s",
    "duration_s",
    "decisions",
    "questions",
    "answers",
    "statements",
    "sketches",
    "wall_s",
    "simulations",
    "planning_s",
    "file",
)


def trials_table(results: list[dict[str, Any]]) -> pd.DataFrame:
    """One row per trial, the arm's parameters as ``param_<name>`` columns."""
    rows = []
    for r in results:
        row = {k: r.get(k) for k in TRIAL_COLUMNS}
        # A result from before sightings were recorded has no such key: unknown, not "never seen".
        row["sighted"] = None if "first_sighting_s" not in r else bool(pd.notna(r["first_sighting_s"]))
        row.update({f"param_{k}": v for k, v in (r.get("params") or {}).items()})
        rows.append(row)
    table = pd.DataFrame(rows, columns=None if rows else list(TRIAL_COLUMNS))
    if len(table):
        for name in ("time_to_capture_s", "first_sighting_s"):
            table[name] = pd.to_numeric(table[name], errors="coerce")
        table["sighted"] = table["sighted"].astype("boolean")
    return table


def _rate(trials: pd.DataFrame) -> float:
    """Planner simulations per wall second over the trials' searches (nan without any)."""
    if not len(trials) or "planning_s" not in trials:
        return math.nan
    seconds = pd.to_numeric(trials["planning_s"], errors="coerce").sum()
    sims = pd.to_numeric(trials["simulations"], errors="coerce").sum()
    return float(sims / seconds) if seconds > 0 else math.nan


def arm_table(study: Study, trials: pd.DataFrame) -> pd.DataFrame:
    """Per arm, in the study's order: trials, captures, rate with its 95% Wilson interval, times to capture."""
    rows = []
    for arm in study.arms:
        t = trials[trials["arm"] == arm.name] if len(trials) else trials
        n = len(t)
        k = int(t["captured"].sum()) if n else 0
        lo, hi = wilson_interval(k, n)
        ttc = t.loc[t["captured"].astype(bool), "time_to_capture_s"] if n else pd.Series(dtype=float)
        sighted, lost, first = _sightings(t)
        rows.append(
            {
                "arm": arm.name,
                **{f"param_{p}": v for p, v in arm.params.items()},
                "trials": n,
                "captured": k,
                "capture_rate": k / n if n else math.nan,
                "ci_low": lo,
                "ci_high": hi,
                "ttc_mean_s": float(ttc.mean()) if len(ttc) else math.nan,
                "ttc_median_s": float(ttc.median()) if len(ttc) else math.nan,
                "sighted": sighted,
                "lost_after_sighting": lost,
                "first_sighting_median_s": first,
                "questions_mean": float(t["questions"].mean()) if n else math.nan,
                "sketches_mean": float(t["sketches"].mean()) if n else math.nan,
                "wall_mean_s": float(t["wall_s"].mean()) if n else math.nan,
                "sims_per_s": _rate(t),
                "paper_rate": study.paper.get(arm.name, math.nan),
            }
        )
    table = pd.DataFrame(rows)
    if len(table):  # counts, with <NA> where the trials' results do not say
        for name in ("sighted", "lost_after_sighting"):
            table[name] = table[name].astype("Int64")
    return table


def _sightings(trials: pd.DataFrame) -> tuple[float, float, float]:
    """(trials whose target was ever in the sensor's view, of those the ones not captured, the median
    time of the first sighting): NaN when a trial's result does not say (written before sightings were
    recorded), or the arm has none."""
    if not len(trials) or trials["sighted"].isna().any():
        return math.nan, math.nan, math.nan
    seen = trials["sighted"].astype(bool)
    lost = seen & ~trials["captured"].astype(bool)
    first = trials.loc[seen, "first_sighting_s"]
    return float(seen.sum()), float(lost.sum()), float(first.median()) if len(first) else math.nan


def comparisons(study: Study, trials: pd.DataFrame) -> list[tuple[Comparison, float]]:
    """Every arm against its control (the study's, or the arm's own) over the seeds both played:
    (capture comparison, Mann-Whitney p of TTC)."""
    out: list[tuple[Comparison, float]] = []
    if not len(trials):
        return out
    for arm in study.arms:
        against = study.control_of(arm)
        if arm.name == against:
            continue
        control = trials[trials["arm"] == against].set_index("seed")
        mine = trials[trials["arm"] == arm.name].set_index("seed")
        seeds = sorted(set(mine.index) & set(control.index))
        if not seeds:
            continue
        a = mine.loc[seeds, "captured"].astype(bool).to_numpy()
        b = control.loc[seeds, "captured"].astype(bool).to_numpy()
        ttc_a = mine.loc[seeds][a]["time_to_capture_s"].dropna().to_numpy()
        ttc_b = control.loc[seeds][b]["time_to_capture_s"].dropna().to_numpy()
        out.append((compare(arm.name, a, against, b, paired=True), mann_whitney(ttc_a, ttc_b)))
    return out


def seed_blocks(trials: pd.DataFrame, arm: str, control: str, block: int) -> pd.DataFrame:
    """``arm`` against ``control`` over disjoint blocks of ``block`` seeds, paired by seed.

    The seeds both arms played are taken in order and cut into consecutive blocks; a last block
    shorter than ``block`` is left out. One row per block: its first and last seed, each arm's
    captures, the seeds only ``arm`` and only ``control`` captured, and McNemar's exact p. This is
    how a result that a large study shows is checked for what a study of ``block`` seeds would have
    said on each part of it. ValueError names an arm the table lacks, the same arm twice, a seed an
    arm played twice, a trial without its outcome, or a block that does not fit.
    """
    if missing := sorted({"arm", "seed", "captured"} - set(trials.columns)):
        raise ValueError(f"the trials lack the column(s) {', '.join(missing)}")
    arms = sorted(str(a) for a in trials["arm"].unique())
    for name in (arm, control):
        if name not in arms:
            raise ValueError(f"no arm {name!r} among the trials (arms: {', '.join(arms) or 'none'})")
    if arm == control:
        raise ValueError(f"the arm {arm!r} is its own control: name two arms")

    def outcomes(name: str) -> pd.Series:
        rows = trials[trials["arm"] == name]
        if rows["captured"].isna().any():
            raise ValueError(f"arm {name!r}: {int(rows['captured'].isna().sum())} trials have no outcome (captured)")
        if (twice := rows["seed"][rows["seed"].duplicated()]).size:
            raise ValueError(f"arm {name!r} played seed {int(twice.iloc[0])} more than once")
        return rows.set_index("seed")["captured"].astype(bool)

    mine, theirs = outcomes(arm), outcomes(control)
    seeds = sorted(set(mine.index) & set(theirs.index))
    if not 1 <= block <= len(seeds):
        raise ValueError(f"a block of {block} seeds does not fit the {len(seeds)} seeds both arms played")
    rows = []
    for start in range(0, len(seeds) - block + 1, block):
        part = seeds[start : start + block]
        a = mine.loc[part].to_numpy()
        b = theirs.loc[part].to_numpy()
        paired = compare(arm, a, control, b, paired=True)
        rows.append(
            {
                "first_seed": int(part[0]),
                "last_seed": int(part[-1]),
                arm: int(a.sum()),
                control: int(b.sum()),
                "only_" + arm: paired.a_only,
                "only_" + control: paired.b_only,
                "mcnemar_p": paired.p,
            }
        )
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class BaselineFigures:
    """The robot alone against the baselines, over the seeds all of them played."""

    alone: str
    """The arm of the robot alone with its planner."""
    trials: int
    rates: dict[str, float]
    """Capture rate of the robot alone and of each baseline."""
    gap: tuple[float, float, float]
    """(alone - random) / (clairvoyant - random) with its 95% bootstrap interval (:func:`gap_closure`)."""
    above_bound: tuple[str, ...]
    """Arms that captured more often than the clairvoyant on the seeds both played (then it is no bound)."""


def baseline_figures(study: Study, trials: pd.DataFrame) -> BaselineFigures | None:
    """How the study's robot alone stands between the random walk and the clairvoyant bound;
    None when the study has no robot-alone arm or lacks those baselines' trials."""
    names = {"random", "clairvoyant"}
    if study.alone is None or not len(trials) or not names <= set(trials["arm"]):
        return None
    by_arm = {a: t.set_index("seed")["captured"].astype(bool) for a, t in trials.groupby("arm")}
    if study.alone not in by_arm:
        return None
    playing = [study.alone, *(name for name in ("random", "heuristic", "clairvoyant") if name in by_arm)]
    seeds = sorted(set.intersection(*(set(by_arm[a].index) for a in playing)))
    if not seeds:
        return None
    rates = {a: float(by_arm[a].loc[seeds].mean()) for a in playing}
    gap = gap_closure(*(by_arm[a].loc[seeds].to_numpy() for a in (study.alone, "random", "clairvoyant")))
    bound = by_arm["clairvoyant"]
    above = []
    for arm, captured in by_arm.items():
        shared = sorted(set(captured.index) & set(bound.index))
        if arm != "clairvoyant" and shared and captured.loc[shared].mean() > bound.loc[shared].mean():
            above.append(arm)
    return BaselineFigures(study.alone, len(seeds), rates, gap, tuple(sorted(above)))


def _varied(arms: pd.DataFrame) -> str:
    """The column of what a study's own arms vary (the baselines' ``param_policy`` is not it)."""
    column: str = next(c for c in arms.columns if c.startswith("param_") and c != "param_policy")
    return column


def _own(arms: pd.DataFrame) -> pd.DataFrame:
    """The study's own arms, without the baseline policies."""
    return arms[arms["param_policy"].isna()] if "param_policy" in arms else arms


def _baselines(arms: pd.DataFrame) -> pd.DataFrame:
    """The baseline arms (random, heuristic, clairvoyant)."""
    return arms[arms["param_policy"].notna()] if "param_policy" in arms else arms.iloc[:0]


def trend(study: Study, arms: pd.DataFrame) -> tuple[str, float, float] | None:
    """For curve studies: (what varies, Cochran-Armitage z, p) over the arms with a numeric x."""
    if study.layout != "curve":
        return None
    arms = _own(arms)
    key = _varied(arms)
    usable = arms[arms[key].notna() & (arms["trials"] > 0)]
    if len(usable) < 2:
        return None
    z, p = cochran_armitage(usable["captured"].tolist(), usable["trials"].tolist(), usable[key].astype(float).tolist())
    return key.removeprefix("param_"), z, p


# -- plots -----------------------------------------------------------------------------------


def _rate_and_errors(arms: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Capture rates and their (2, n) error bars from the Wilson interval columns."""
    rate = arms["capture_rate"].to_numpy(dtype=float)
    low, high = arms["ci_low"].to_numpy(dtype=float), arms["ci_high"].to_numpy(dtype=float)
    return rate, np.clip(np.vstack([rate - low, high - rate]), 0, None)  # rounding must not make a bar negative


def _bars(study: Study, arms: pd.DataFrame, path: Path) -> None:
    fig = Figure(figsize=(max(5.0, 1.1 * len(arms)), 4.0))
    ax = fig.subplots()
    x = np.arange(len(arms))
    rate, err = _rate_and_errors(arms)
    ax.bar(x, rate, yerr=err, capsize=4, color="#4c78a8", label="HARPS (this)")
    if arms["paper_rate"].notna().any():
        ax.scatter(x, arms["paper_rate"], marker="D", color="#e45756", zorder=3, label="paper")
    ax.set_xticks(x, arms["arm"], rotation=30 if len(arms) > 4 else 0, ha="right" if len(arms) > 4 else "center")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("capture rate (95% Wilson interval)")
    ax.set_title(f"harps study {study.name}: n = {int(arms['trials'].max())} per arm")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _heatmap(study: Study, arms: pd.DataFrame, path: Path) -> None:
    grid = _own(arms)
    grid = grid[grid["param_true"].notna()]
    trues = sorted(grid["param_true"].unique())
    assumed = sorted(grid["param_assumed"].unique())
    matrix = np.full((len(trues), len(assumed)), np.nan)
    for _, row in grid.iterrows():
        matrix[trues.index(row["param_true"]), assumed.index(row["param_assumed"])] = row["capture_rate"]
    fig = Figure(figsize=(5.5, 4.5))
    ax = fig.subplots()
    image = ax.imshow(matrix, origin="lower", vmin=0.0, vmax=1.0, cmap="viridis")
    for i in range(len(trues)):
        for j in range(len(assumed)):
            if np.isfinite(matrix[i, j]):
                ax.text(
                    j,
                    i,
                    f"{matrix[i, j]:.2f}",
                    ha="center",
                    va="center",
                    color="white" if matrix[i, j] < 0.6 else "black",
                )
    ax.set_xticks(range(len(assumed)), [f"{v:g}" for v in assumed])
    ax.set_yticks(range(len(trues)), [f"{v:g}" for v in trues])
    ax.set_xlabel(f"assumed {study.name}")
    ax.set_ylabel(f"true {study.name}")
    none = arms[arms["arm"] == study.control]["capture_rate"]
    reference = f" (robot alone {float(none.iloc[0]):.2f})" if len(none) and np.isfinite(none.iloc[0]) else ""
    ax.set_title(f"capture rate by {study.name}{reference}")
    fig.colorbar(image, ax=ax, label="capture rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _curve(study: Study, arms: pd.DataFrame, path: Path) -> None:
    baselines = _baselines(arms)
    arms = _own(arms)
    key = _varied(arms)
    on = arms[arms[key].notna()]
    x = on[key].astype(float).to_numpy()
    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.subplots()
    rate, err = _rate_and_errors(on)
    ax.errorbar(x, rate, yerr=err, marker="o", capsize=3, color="#4c78a8", label="capture rate (95% Wilson)")
    off = arms[arms[key].isna()]
    if len(off):
        ax.axhline(float(off["capture_rate"].iloc[0]), color="#e45756", linestyle="--", label=str(off["arm"].iloc[0]))
    for (_, row), style in zip(baselines.iterrows(), (":", "-.", (0, (1, 3))), strict=False):
        ax.axhline(float(row["capture_rate"]), color="#7f7f7f", linestyle=style, label=f"{row['arm']} (baseline)")
    ax.set_ylim(0, 1.05)
    ax.set_xlabel(study.x_label or key.removeprefix("param_"))
    ax.set_ylabel("capture rate")
    ax.set_title(f"harps study {study.name}")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _times(study: Study, trials: pd.DataFrame, path: Path) -> None:
    """Kaplan-Meier curves of the times to capture, one per arm (:func:`~harps.analysis.plots.plot_capture_times`)."""
    plot_capture_times(trials, trials["arm"], path, f"harps study {study.name}: time to capture")


def _belief_errors(study: Study, results: list[dict[str, Any]], path: Path) -> bool:
    """The belief's error over time per arm (:func:`~harps.analysis.plots.plot_belief_errors`), from
    the samples each trial's result carries; False (and no file) when none does."""
    errors: dict[str, list[list[float]]] = {arm.name: [] for arm in study.arms}
    for r in results:
        samples = r.get("belief_error_m")
        if samples and r.get("arm") in errors:
            errors[str(r["arm"])].append([float(x) for x in samples])
    if not any(errors.values()):
        return False
    plot_belief_errors(errors, BELIEF_ERROR_EVERY_S, path, f"harps study {study.name}: belief error")
    return True


# -- the report --------------------------------------------------------------------------------


def _fmt(v: Any, digits: int = 2) -> str:
    if v is None or v is pd.NA or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _finite(v: float) -> float | None:
    """``v``, or None where JSON would need NaN."""
    return v if math.isfinite(v) else None


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def write_report(study: Study, results: list[dict[str, Any]], out_dir: Path, command: str) -> dict[str, Any]:
    """Write ``trials.csv``, ``arms.csv``, the PNGs and ``report.md`` into ``out_dir``; return the figures as JSON."""
    out_dir.mkdir(parents=True, exist_ok=True)
    software = software_versions()
    trials = trials_table(results)
    arms = arm_table(study, trials)
    tests = comparisons(study, trials)
    figures = baseline_figures(study, trials)
    trend_result = trend(study, arms)
    trials.to_csv(out_dir / "trials.csv", index=False)
    arms.to_csv(out_dir / "arms.csv", index=False)
    plots = []
    if len(trials):
        drawer = {"bars": _bars, "heatmap": _heatmap, "curve": _curve}[study.layout]
        drawer(study, arms, out_dir / "capture.png")
        _times(study, trials, out_dir / "times.png")
        plots = ["capture.png", "times.png"]
        if _belief_errors(study, results, out_dir / "belief.png"):
            plots.append("belief.png")
    lines = [
        f"# harps study {study.name}",
        "",
        study.description,
        "",
        f"Command: `{command}`",
        "",
        f"Report written by: {describe_software(software)} (each trial's log names the software that played it)",
        "",
        "| arm | trials | captured | capture rate | 95% interval | mean TTC (s) | median TTC (s) | seen | "
        "lost after a sighting | median first sighting (s) | paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, a in arms.iterrows():
        lines.append(
            f"| {a['arm']} | {a['trials']} | {a['captured']} | {_fmt(a['capture_rate'])} | "
            f"{_fmt(a['ci_low'])} to {_fmt(a['ci_high'])} | {_fmt(a['ttc_mean_s'], 0)} | "
            f"{_fmt(a['ttc_median_s'], 0)} | {_fmt(a['sighted'], 0)} | {_fmt(a['lost_after_sighting'], 0)} | "
            f"{_fmt(a['first_sighting_median_s'], 0)} | {_fmt(a['paper_rate'])} |"
        )
    if tests:
        lines += [
            "",
            "Each arm against its control over the same seeds: McNemar's exact test on the discordant "
            "trials (captured by one arm only), the paper's binomial test, and Mann-Whitney on the times to capture.",
            "",
            "| arm | control | rate | control rate | only arm | only control | McNemar p | binomial p | TTC p |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c, p_ttc in tests:
            lines.append(
                f"| {c.a} | {c.b} | {_fmt(c.rate_a)} | {_fmt(c.rate_b)} | {c.a_only} | {c.b_only} | {_p(c.p)} | "
                f"{_p(c.p_binomial)} | {_p(p_ttc)} |"
            )
    if figures is not None:
        lo, hi = figures.gap[1], figures.gap[2]
        rates = figures.rates
        lines += [
            "",
            f"The robot alone (`{figures.alone}`, {_fmt(rates[figures.alone])}) closes "
            f"{_fmt(figures.gap[0])} (95% bootstrap interval {_fmt(lo)} to {_fmt(hi)}) of the gap between the "
            f"random walk ({_fmt(rates['random'])}) and the clairvoyant bound ({_fmt(rates['clairvoyant'])}), "
            f"over the {figures.trials} seeds all of them played."
            + (f" The belief heuristic captured {_fmt(rates['heuristic'])}." if "heuristic" in rates else ""),
            "",
            "The clairvoyant is an upper bound on these seeds: no arm captured more often."
            if not figures.above_bound
            else f"**The clairvoyant is no bound here**: {', '.join(figures.above_bound)} captured more often.",
        ]
    if trend_result is not None:
        what, z, p = trend_result
        direction = "rises" if z > 0 else "falls"
        lines += [
            "",
            f"Trend (Cochran-Armitage over {what}): z = {z:.2f}, p = {_p(p)}: the capture rate {direction} "
            f"with {what}{'' if p < 0.05 else ' (not significantly)'}.",
        ]
    lines += [""] + [f"![{p}]({p})" for p in plots]
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    return {
        "study": study.name,
        "arms": [
            {k: (None if v is pd.NA or (isinstance(v, float) and not math.isfinite(v)) else v) for k, v in row.items()}
            for row in arms.to_dict(orient="records")
        ],
        "comparisons": [
            {
                "arm": c.a,
                "control": c.b,
                "rate": c.rate_a,
                "control_rate": c.rate_b,
                "test": c.test,
                "p": c.p,
                "p_binomial": _finite(c.p_binomial),
                "arm_only": c.a_only,
                "control_only": c.b_only,
                "p_time_to_capture": None if not math.isfinite(t) else t,
            }
            for c, t in tests
        ],
        "sims_per_s": _finite(_rate(trials)),
        "baselines": None
        if figures is None
        else {
            "alone": figures.alone,
            "trials": figures.trials,
            "rates": figures.rates,
            "gap_closure": _finite(figures.gap[0]),
            "gap_closure_ci": [_finite(figures.gap[1]), _finite(figures.gap[2])],
            "above_bound": list(figures.above_bound),
        },
        "trend": None
        if trend_result is None
        else {"over": trend_result[0], "z": trend_result[1], "p": trend_result[2]},
        "software": software,
        "report": str(out_dir / "report.md"),
    }
