"""A study's paired comparison of two arms, block by block over disjoint runs of its seeds.

Run: ``python -m benchmarks.seed_blocks logs/studies/human [--arm human] [--control none]
[--block 250] [--alpha 0.001]``, on a study folder that ``harps study`` has finished (it reads the
folder's ``trials.csv``). The seeds both arms played are cut, in order, into blocks of ``--block``
(a shorter last block is left out); each block gets both arms' captures, the discordant seeds each
way and McNemar's exact p, and the last line counts the blocks below ``--alpha``. A study of 2000
seeds so says what each of eight 250-seed studies on its seeds would have found, which is what
the README gives beside a target set at N = 250.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from harps.analysis.study_report import seed_blocks
from harps.cli.arguments import OneLineParser, positive_int, significance


def block_table(blocks: pd.DataFrame, arm: str, control: str, alpha: float) -> str:
    """The blocks as a markdown table, and a last line counting those with p below ``alpha``."""
    lines = [
        f"| seeds | {arm} | {control} | only {arm} / only {control} | McNemar p |",
        "|---|---|---|---|---|",
    ]
    for r in blocks.to_dict("records"):  # arms' names need not be identifiers ("predictive-alone")
        lines.append(
            f"| {r['first_seed']}-{r['last_seed']} | {r[arm]} | {r[control]} |"
            f" {r['only_' + arm]} / {r['only_' + control]} | {r['mcnemar_p']:.2g} |"
        )
    below = int((blocks["mcnemar_p"] < alpha).sum())
    median = float(blocks["mcnemar_p"].median())
    lines.append(f"\np < {alpha:g} in {below} of {len(blocks)} blocks; median p {median:.2g}")
    return "\n".join(lines)


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path, help="a finished study folder (holding trials.csv)")
    parser.add_argument("--arm", default="human", help="the arm tested (default human)")
    parser.add_argument("--control", default="none", help="the arm it is paired with (default none)")
    parser.add_argument("--block", type=positive_int, default=250, help="seeds per block (default 250)")
    parser.add_argument("--alpha", type=significance, default=0.001, help="the threshold counted (default 0.001)")
    args = parser.parse_args()
    table = args.study / "trials.csv"
    if not table.is_file():
        parser.error(f"no trials.csv in {args.study}: give a folder harps study has finished (it writes the file last)")
    try:
        trials = pd.read_csv(table)
        blocks = seed_blocks(trials, args.arm, args.control, args.block)
    except (ValueError, KeyError, pd.errors.ParserError) as exc:
        parser.error(f"{table}: {exc}")
    print(block_table(blocks, args.arm, args.control, args.alpha))


if __name__ == "__main__":
    main()
