"""Subset power: McNemar p-values of studies drawn from seeds already run."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.subset_power import subset_p_values
from harps.analysis.statistics import mcnemar_exact


def test_drawing_every_seed_gives_the_full_studys_p() -> None:
    """A subset as large as the study is the study itself, every time."""
    p = subset_p_values(141, 24, 1000, 1000, 5, np.random.default_rng(1))
    assert np.all(p == mcnemar_exact(141, 24))


def test_the_drawn_discordant_pairs_average_the_subsets_share() -> None:
    """A quarter of the seeds holds a quarter of each kind of discordant seed on average: with
    20,000 draws the mean p-value's pairs come out near (35, 6), and the share of draws reaching
    p < 0.001 for the human study's held-out counts is 0.95 within 0.01 (fixed seed)."""
    p = subset_p_values(141, 24, 1000, 250, 20000, np.random.default_rng(0))
    assert abs(float((p < 0.001).mean()) - 0.953) < 0.01
    assert np.median(p) < 1e-4


def test_without_an_effect_few_draws_are_significant() -> None:
    """Equal discordant counts: under 5% of the draws reach p < 0.05 (1.3% here: McNemar's exact
    test is conservative, and a subset of a finite population varies less than a fresh sample),
    and under 0.1% reach p < 0.001."""
    p = subset_p_values(60, 60, 1000, 250, 5000, np.random.default_rng(2))
    assert float((p < 0.05).mean()) < 0.05
    assert float((p < 0.001).mean()) < 0.001


@pytest.mark.parametrize(
    ("only_a", "only_b", "seeds", "n"), [(-1, 2, 10, 5), (6, 6, 10, 5), (1, 1, 10, 0), (1, 1, 10, 11)]
)
def test_impossible_counts_are_refused(only_a: int, only_b: int, seeds: int, n: int) -> None:
    with pytest.raises(ValueError, match="need 0 <= only_a"):
        subset_p_values(only_a, only_b, seeds, n, 10, np.random.default_rng(0))
