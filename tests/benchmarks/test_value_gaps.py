"""The value-gap benchmark's figures on returns whose answer is known."""

from __future__ import annotations

import numpy as np

from benchmarks.value_gaps import complete_rows, decision_figures, preferred_tie


def test_tied_moves_are_a_coin_toss_and_separated_ones_agree() -> None:
    """Two moves of equal mean: two searches agree about half the time (0.5 + sampling, 200
    draws: within 0.1) and lose nothing; a gap of 1 sd with 1000 rows per search: they agree."""
    rng = np.random.default_rng(0)
    tied = rng.normal(10.0, 1.0, size=(40_000, 2))
    figures = decision_figures(tied, [2000], 200, rng)
    assert figures is not None
    assert abs(figures["agreement"]["highest mean"][2000] - 0.5) < 0.1
    assert abs(figures["loss_share"]["highest mean"][2000]) < 0.01
    assert figures["sims_to_separate"] > 10_000  # a gap of sampling noise only
    apart = np.column_stack([rng.normal(10.0, 1.0, 40_000), rng.normal(9.0, 1.0, 40_000)])
    figures = decision_figures(apart, [2000], 200, rng)
    assert figures is not None
    assert figures["agreement"]["highest mean"][2000] == 1.0
    assert abs(figures["gap_sd"] - 1.0 / np.sqrt(2.0)) < 0.02
    # 2 * sd(diff) / gap squared, times the two moves: 2 * (2 * 1.414 / 1) ** 2 = 16
    assert 14 < figures["sims_to_separate"] < 18
    # a budget whose draws would overlap the reference rows is left out
    assert 40_000 not in decision_figures(apart, [40_000], 10, rng)["agreement"]["highest mean"]  # type: ignore[index]


def test_a_tie_break_agrees_on_ties_and_gives_up_a_clear_winner_never() -> None:
    """Tied moves: the preferred one every time; a move better by 1 sd (22 standard errors at
    1000 rows): chosen whatever the preference."""
    rng = np.random.default_rng(1)
    tied = rng.normal(10.0, 1.0, size=(40_000, 2))
    rules = {"prefer the second": preferred_tie(np.array([0.0, 1.0]), 2.0)}
    figures = decision_figures(tied, [2000], 200, rng, rules)
    assert figures is not None
    assert figures["agreement"]["prefer the second"][2000] > 0.9
    apart = np.column_stack([rng.normal(10.0, 1.0, 40_000), rng.normal(9.0, 1.0, 40_000)])
    figures = decision_figures(apart, [2000], 200, rng, rules)
    assert figures is not None
    assert figures["agreement"]["prefer the second"][2000] == 1.0
    assert abs(figures["loss_share"]["prefer the second"][2000]) < 1e-9


def test_illegal_moves_and_unfinished_sweeps_are_dropped() -> None:
    returns = np.array([[1.0, np.nan, 2.0], [3.0, np.nan, 4.0], [5.0, np.nan, np.nan]])
    rows, legal = complete_rows(returns)
    np.testing.assert_array_equal(rows, [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(legal, [True, False, True])
