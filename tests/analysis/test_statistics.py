"""Capture statistics against hand-worked and textbook values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from harps.analysis.statistics import (
    cochran_armitage,
    compare,
    gap_closure,
    kaplan_meier,
    mann_whitney,
    mcnemar_exact,
    wilson_interval,
)


def test_wilson_interval_textbook_values() -> None:
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    assert wilson_interval(15, 148) == pytest.approx((0.0624, 0.1605), abs=1e-4)  # Newcombe (1998), method 3
    assert wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)  # the same table
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_mcnemar_is_the_binomial_on_discordant_pairs() -> None:
    assert mcnemar_exact(0, 5) == pytest.approx(2 * 0.5**5)
    assert mcnemar_exact(3, 3) == pytest.approx(1.0)
    assert mcnemar_exact(0, 0) == 1.0


def test_paired_comparison_counts_discordant_trials() -> None:
    a = [True, True, True, False, True, True]
    b = [True, False, False, False, False, True]
    c = compare("human", a, "none", b, paired=True)
    assert (c.a_only, c.b_only, c.test) == (3, 0, "mcnemar")
    assert c.p == pytest.approx(0.25)
    assert c.rate_a == pytest.approx(5 / 6)
    assert c.rate_b == pytest.approx(2 / 6)
    assert c.p_binomial == pytest.approx(stats.binomtest(5, 6, 2 / 6).pvalue)
    with pytest.raises(ValueError, match="same trials"):
        compare("a", a, "b", b[:3], paired=True)


def test_unpaired_comparison_is_fisher() -> None:
    c = compare("a", [True] * 8 + [False] * 2, "b", [True] * 3 + [False] * 7, paired=False)
    assert c.test == "fisher"
    assert c.p == pytest.approx(stats.fisher_exact([[8, 2], [3, 7]]).pvalue)


def test_cochran_armitage_with_two_groups_is_the_chi_square_test() -> None:
    z, p = cochran_armitage([1, 5], [10, 10], [0, 1])
    chi2, p_chi2, _, _ = stats.chi2_contingency([[1, 9], [5, 5]], correction=False)
    assert z == pytest.approx(math.sqrt(chi2))
    assert p == pytest.approx(p_chi2)
    assert z > 0  # the rate rises with the score
    z_flat, p_flat = cochran_armitage([5, 5, 5], [10, 10, 10], [1, 2, 3])
    assert z_flat == pytest.approx(0.0)
    assert p_flat == pytest.approx(1.0)


def test_mann_whitney_on_capture_times() -> None:
    rng = np.random.default_rng(0)
    fast, slow = rng.exponential(100, 60), rng.exponential(200, 60)
    assert mann_whitney(fast, slow) < 0.01
    assert math.isnan(mann_whitney([], [1.0]))


def test_wilson_interval_contains_the_rate_at_the_ends() -> None:
    for n in (1, 7, 50, 250):
        lo, hi = wilson_interval(n, n)
        assert hi == 1.0
        assert lo < 1.0
        lo, hi = wilson_interval(0, n)
        assert lo == 0.0
        assert hi > 0.0


def test_gap_closure_and_its_interval() -> None:
    """60 of 100 for the random walk, 100 for the bound, 84 for the planner: 0.6 of the gap; the
    bootstrap interval holds the estimate and is as wide as the binomial noise of 100 trials."""
    floor = np.zeros(100, dtype=bool)
    floor[:60] = True
    bound = np.ones(100, dtype=bool)
    planner = np.zeros(100, dtype=bool)
    planner[:84] = True
    estimate, lo, hi = gap_closure(planner, floor, bound)
    assert estimate == pytest.approx(0.6)
    assert lo < 0.6 < hi
    assert 0.1 < hi - lo < 0.5
    assert gap_closure(planner, floor, bound, seed=1) != (estimate, lo, hi)  # another resampling
    same = np.ones(10, dtype=bool)
    assert all(np.isnan(v) for v in gap_closure(same, same, same))  # no gap: no figure
    with pytest.raises(ValueError, match="same trials"):
        gap_closure(planner, floor, bound[:50])


def test_kaplan_meier_matches_a_hand_computed_example() -> None:
    """Captures at 10, 20, 20 and 40 s; trials censored at 30 and 50 s (timed out or cut).
    At 10: 6 at risk, 1 capture -> 5/6. At 20: 5 at risk, 2 -> 5/6 * 3/5 = 1/2. At 40: 2 at risk
    (the one censored at 30 has left), 1 -> 1/4."""
    t, survival = kaplan_meier([10, 20, 20, 30, 40, 50], [True, True, True, False, True, False])
    assert t.tolist() == [0.0, 10.0, 20.0, 40.0]
    np.testing.assert_allclose(survival, [1.0, 5 / 6, 1 / 2, 1 / 4])


def test_kaplan_meier_counts_timed_out_trials_instead_of_dropping_them() -> None:
    """Two captured at 100 s of four: a plot of the captured trials only would say 1.0 by 100 s."""
    t, survival = kaplan_meier([100, 100, 600, 600], [True, True, False, False])
    assert 1.0 - survival[-1] == 0.5
    assert t[-1] == 100.0
    t, survival = kaplan_meier([600.0, float("nan")], [False, True])  # nothing captured; NaN ignored
    assert t.tolist() == [0.0]
    assert survival.tolist() == [1.0]
