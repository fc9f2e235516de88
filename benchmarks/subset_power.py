"""How often a smaller study, drawn from seeds already run, would reach a paired test's threshold.

Run: ``python -m benchmarks.subset_power --only-a 141 --only-b 24 --seeds 1000 --n 250
[--alpha 0.001] [--draws 20000]``: of ``--seeds`` paired seeds, ``--only-a`` were captured only by
arm A and ``--only-b`` only by arm B (the rest by both or neither). It draws ``--n`` of those seeds
at random, without replacement, ``--draws`` times, and prints the share of draws whose McNemar
exact p is below ``--alpha``, and the median p. This is how the README judges whether a study of
250 seeds missing a threshold that 1000 seeds clear says more about the draw than the effect.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from harps.analysis.statistics import mcnemar_exact
from harps.cli.arguments import OneLineParser, non_negative_int, positive_int, significance


def subset_p_values(only_a: int, only_b: int, seeds: int, n: int, draws: int, rng: np.random.Generator) -> np.ndarray:
    """McNemar's exact p of ``draws`` random ``n``-seed subsets of ``seeds`` paired seeds, of which
    ``only_a`` were captured by arm A alone and ``only_b`` by arm B alone."""
    concordant = seeds - only_a - only_b
    if min(only_a, only_b, concordant) < 0 or not 0 < n <= seeds or draws < 1:
        raise ValueError(
            f"need 0 <= only_a, only_b and only_a + only_b <= seeds, 0 < n <= seeds and draws >= 1;"
            f" got only_a={only_a}, only_b={only_b}, seeds={seeds}, n={n}, draws={draws}"
        )
    counts = rng.multivariate_hypergeometric([only_a, only_b, concordant], n, size=draws)
    p_of = cache(mcnemar_exact)  # a few hundred distinct pairs among the draws
    return np.array([p_of(int(a), int(b)) for a, b, _ in counts])


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only-a", type=non_negative_int, required=True, help="seeds only arm A captured")
    parser.add_argument("--only-b", type=non_negative_int, required=True, help="seeds only arm B captured")
    parser.add_argument("--seeds", type=positive_int, required=True, help="paired seeds those counts come from")
    parser.add_argument("--n", type=positive_int, default=250, help="seeds per drawn study (default 250)")
    parser.add_argument("--alpha", type=significance, default=0.001, help="the threshold (default 0.001)")
    parser.add_argument("--draws", type=positive_int, default=20000, help="studies drawn (default 20000)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="the draws' random seed (default 0)")
    args = parser.parse_args()
    try:
        p = subset_p_values(args.only_a, args.only_b, args.seeds, args.n, args.draws, np.random.default_rng(args.seed))
    except ValueError as exc:
        parser.error(str(exc))
    print(
        f"{args.n} of {args.seeds} seeds ({args.only_a} vs {args.only_b} discordant), {args.draws} draws:"
        f" p < {args.alpha:g} in {float((p < args.alpha).mean()):.3f} of them; median p {float(np.median(p)):.2g}"
    )


if __name__ == "__main__":
    main()
