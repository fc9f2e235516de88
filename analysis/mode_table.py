"""Sessions grouped by mode, in the style of the paper's Table III (human-subject results).

Per mode: trials, captures, the capture rate with its Wilson interval, time to capture of the
captured trials (mean and standard deviation, as the paper gives it), workload (RTLX) and trust
(MDMT capacity trust), each the mean and standard error over the sessions that filled in the
questionnaire. Each mode with a human is compared with ``robot`` (no human) as the paper did:
the exact binomial test of its captures against the robot's rate, and Fisher's exact test
(console sessions are not paired by seed); time to capture by Mann-Whitney U.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from harps.analysis.statistics import compare, mann_whitney, wilson_interval

MODE_ORDER = ("active", "passive", "both", "robot")
"""The paper's column order; simulated-operator conditions follow their mode, others come last."""
CONTROL = "robot"

MODE_COLUMNS: tuple[str, ...] = (
    "mode",
    "n",
    "cut",
    "captured",
    "capture_rate",
    "ci_low",
    "ci_high",
    "ttc_mean_s",
    "ttc_sd_s",
    "rtlx_mean",
    "rtlx_se",
    "rtlx_n",
    "trust_mean",
    "trust_se",
    "trust_n",
    "p_binomial_vs_robot",
    "p_fisher_vs_robot",
    "p_ttc_vs_robot",
)


def _mean_se(values: pd.Series) -> tuple[float, float, int]:
    v = values.astype(float).dropna().to_numpy()
    if len(v) == 0:
        return math.nan, math.nan, 0
    se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return float(v.mean()), se, len(v)


def condition(mode: Any, human: Any, policy: Any = "pomcp") -> str:
    """The column a trial belongs to: its mode for a person at the console; "robot" for the robot
    alone whatever the mode says (``harps sim --human none`` logs mode "both"); "<mode> (sim)" for
    the simulated operator, so simulated and human-subject trials never pool; "<policy> (baseline)"
    for a baseline policy, which is no robot planning."""
    if isinstance(policy, str) and policy != "pomcp":
        return f"{policy} (baseline)"
    if mode == CONTROL or human == "none":
        return CONTROL
    return str(mode) if human in ("operator", None) or pd.isna(human) else f"{mode} ({human})"


def _order(name: str) -> tuple[int, bool, str]:
    base = name.split(" ")[0]
    return MODE_ORDER.index(base) if base in MODE_ORDER else len(MODE_ORDER), " " in name, name


def mode_table(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per condition (:func:`condition`; columns :data:`MODE_COLUMNS`) from a metrics table.

    Unreadable files and cut sessions (killed mid-trial: their outcome is unknown, not a miss) are
    left out; ``cut`` counts the latter per condition.
    """
    good = trials[trials["error"].isna()] if "error" in trials else trials
    good = good[good["mode"].notna()]
    policies = good["policy"] if "policy" in good else pd.Series("pomcp", index=good.index)
    good = good.assign(
        condition=[condition(m, h, p) for m, h, p in zip(good["mode"], good["human"], policies, strict=True)]
    )
    cut = good["cut"].astype(bool)
    cut_counts = good[cut]["condition"].value_counts()
    good = good[~cut]
    modes = sorted(set(good["condition"]), key=_order)
    control = good[good["condition"] == CONTROL]
    control_captured = control["captured"].astype(bool).to_numpy()
    control_ttc = control.loc[control["captured"].astype(bool), "time_to_capture_s"].astype(float).to_numpy()
    rows: list[dict[str, Any]] = []
    for mode in modes:
        group = good[good["condition"] == mode]
        captured = group["captured"].astype(bool).to_numpy()
        ttc = group.loc[group["captured"].astype(bool), "time_to_capture_s"].astype(float).to_numpy()
        low, high = wilson_interval(int(captured.sum()), len(captured))
        rtlx = _mean_se(group["rtlx"])
        trust = _mean_se(group["mdmt_trust"])
        row: dict[str, Any] = {
            "mode": mode,
            "n": len(group),
            "cut": int(cut_counts.get(mode, 0)),
            "captured": int(captured.sum()),
            "capture_rate": float(captured.mean()),
            "ci_low": low,
            "ci_high": high,
            "ttc_mean_s": float(ttc.mean()) if len(ttc) else math.nan,
            "ttc_sd_s": float(np.std(ttc, ddof=1)) if len(ttc) > 1 else math.nan,
            "rtlx_mean": rtlx[0],
            "rtlx_se": rtlx[1],
            "rtlx_n": rtlx[2],
            "trust_mean": trust[0],
            "trust_se": trust[1],
            "trust_n": trust[2],
            "p_binomial_vs_robot": math.nan,
            "p_fisher_vs_robot": math.nan,
            "p_ttc_vs_robot": math.nan,
        }
        if mode != CONTROL and len(control_captured):
            test = compare(mode, captured, CONTROL, control_captured, paired=False)
            row["p_binomial_vs_robot"], row["p_fisher_vs_robot"] = test.p_binomial, test.p
            row["p_ttc_vs_robot"] = mann_whitney(ttc, control_ttc)
        rows.append(row)
    return pd.DataFrame(rows, columns=list(MODE_COLUMNS))


def wants_mode_table(trials: pd.DataFrame) -> bool:
    """Group by mode when the sessions span more than one mode, or any came from the console."""
    good = trials[trials["error"].isna()] if "error" in trials else trials
    return good["mode"].nunique() > 1 or bool((good["human"] == "operator").any())
