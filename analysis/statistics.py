"""Statistics for capture studies: Wilson intervals, paired and unpaired tests, a trend test.

Capture is a yes/no outcome per trial. Arms of a study play the same seeds, so two arms are
compared trial by trial with McNemar's exact test (the discordant pairs, binomial at 1/2); when
trials are not paired, Fisher's exact test on the 2 x 2 table. The paper used a binomial test
of one arm's captures against the other's rate; it is here too, for comparison with its
p-values. A trend over ordered arms (sketch rate, sketch count) uses the Cochran-Armitage test.
Times to capture are compared with the Mann-Whitney U test over the captured trials.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ((nan, nan) with no trials)."""
    if trials <= 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2.0 * trials)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / trials + z * z / (4.0 * trials * trials)) / denominator
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)  # exact ends: rounding must not put p outside
    return lo, hi


@dataclass(frozen=True)
class Comparison:
    """Two arms' capture rates and the tests between them."""

    a: str
    b: str
    n_a: int
    n_b: int
    rate_a: float
    rate_b: float
    test: str
    """"mcnemar" (paired) or "fisher" (unpaired): the test ``p`` comes from."""
    p: float
    """Two-sided p-value of ``test``."""
    p_binomial: float
    """Two-sided binomial test of a's captures against b's rate (the paper's test)."""
    a_only: int | None = None
    """Paired: trials a captured and b did not."""
    b_only: int | None = None
    """Paired: trials b captured and a did not."""


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """McNemar's exact two-sided p-value from the discordant pair counts."""
    n = a_only + b_only
    if n == 0:
        return 1.0
    return float(stats.binomtest(a_only, n, 0.5).pvalue)


def compare(
    name_a: str,
    captured_a: Sequence[bool] | np.ndarray,
    name_b: str,
    captured_b: Sequence[bool] | np.ndarray,
    *,
    paired: bool,
) -> Comparison:
    """Compare arm a with arm b. ``paired``: element i of both is the same trial seed."""
    a = np.asarray(captured_a, dtype=bool)
    b = np.asarray(captured_b, dtype=bool)
    rate_a = float(a.mean()) if len(a) else math.nan
    rate_b = float(b.mean()) if len(b) else math.nan
    # Against a control that always (or never) captured, the binomial test's null rate is 0 or 1 and
    # any difference looks infinitely significant: no p-value then (Fisher and McNemar still apply).
    degenerate = not len(a) or not len(b) or rate_b in (0.0, 1.0)
    p_binomial = math.nan if degenerate else float(stats.binomtest(int(a.sum()), len(a), rate_b).pvalue)
    if paired:
        if len(a) != len(b):
            raise ValueError(f"paired arms need the same trials: {name_a} has {len(a)}, {name_b} {len(b)}")
        a_only = int(np.sum(a & ~b))
        b_only = int(np.sum(~a & b))
        return Comparison(
            name_a,
            name_b,
            len(a),
            len(b),
            rate_a,
            rate_b,
            "mcnemar",
            mcnemar_exact(a_only, b_only),
            p_binomial,
            a_only,
            b_only,
        )
    table = [[int(a.sum()), int((~a).sum())], [int(b.sum()), int((~b).sum())]]
    p = float(stats.fisher_exact(table).pvalue) if len(a) and len(b) else math.nan
    return Comparison(name_a, name_b, len(a), len(b), rate_a, rate_b, "fisher", p, p_binomial)


def cochran_armitage(successes: Sequence[int], trials: Sequence[int], scores: Sequence[float]) -> tuple[float, float]:
    """Cochran-Armitage trend test over ordered groups: (z, two-sided p). z > 0: rates rise with the score."""
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    x = np.asarray(scores, dtype=float)
    total = n.sum()
    if total == 0:
        return math.nan, math.nan
    p = k.sum() / total
    t = float(np.sum(x * (k - n * p)))
    variance = p * (1 - p) * (np.sum(n * x * x) - np.sum(n * x) ** 2 / total)
    if variance <= 0:
        return 0.0, 1.0
    z = t / math.sqrt(variance)
    return z, float(2.0 * stats.norm.sf(abs(z)))


def mann_whitney(times_a: Sequence[float] | np.ndarray, times_b: Sequence[float] | np.ndarray) -> float:
    """Two-sided Mann-Whitney U p-value of two samples of capture times (nan if either is empty)."""
    if len(times_a) == 0 or len(times_b) == 0:
        return math.nan
    return float(stats.mannwhitneyu(times_a, times_b, alternative="two-sided").pvalue)


def gap_closure(
    planner: Sequence[bool] | np.ndarray,
    floor: Sequence[bool] | np.ndarray,
    bound: Sequence[bool] | np.ndarray,
    *,
    resamples: int = 10_000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """How much of the gap from ``floor`` (the random walk) to ``bound`` (the clairvoyant) the
    planner closes, in capture rate: (planner - floor) / (bound - floor), with a percentile
    bootstrap interval that resamples seeds (element i of all three is the same seed).

    (nan, nan, nan) when the arms are empty or the gap is zero; resamples with no gap are left out.
    """
    a, f, b = (np.asarray(x, dtype=float) for x in (planner, floor, bound))
    if not (len(a) == len(f) == len(b)):
        raise ValueError(f"paired arms need the same trials: {len(a)}, {len(f)} and {len(b)}")
    gap = b.mean() - f.mean() if len(a) else 0.0
    if not gap > 0:
        return math.nan, math.nan, math.nan
    estimate = float((a.mean() - f.mean()) / gap)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(a), size=(resamples, len(a)))
    gaps = b[picks].mean(axis=1) - f[picks].mean(axis=1)
    kept = gaps > 0
    ratios = (a[picks].mean(axis=1)[kept] - f[picks].mean(axis=1)[kept]) / gaps[kept]
    tail = (1.0 - confidence) / 2.0 * 100.0
    lo, hi = np.percentile(ratios, [tail, 100.0 - tail])
    return estimate, float(lo), float(hi)


def kaplan_meier(
    times: Sequence[float] | np.ndarray, captured: Sequence[bool] | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Kaplan-Meier estimate of the fraction of trials not yet captured over time.

    ``times``: each trial's time to capture, or for a trial that was not captured the time it
    ended (censored there: the flight limit, or a cut). Returns (event times, survival just after
    each), starting at (0, 1), for a step plot (``where="post"``). 1 - survival is the capture
    probability by then, with the timed-out trials counted as "not yet" rather than dropped.
    """
    t = np.asarray(times, dtype=float)
    event = np.asarray(captured, dtype=bool)
    keep = np.isfinite(t)
    t, event = t[keep], event[keep]
    steps_t, steps_s = [0.0], [1.0]
    survival = 1.0
    for moment in np.unique(t[event]):
        at_risk = int(np.sum(t >= moment))
        captures = int(np.sum((t == moment) & event))
        if at_risk:
            survival *= 1.0 - captures / at_risk
        steps_t.append(float(moment))
        steps_s.append(survival)
    return np.array(steps_t), np.array(steps_s)
