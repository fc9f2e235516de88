"""A study's paired comparison block by block: the counts and p of each disjoint run of seeds."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from benchmarks.seed_blocks import block_table, main
from harps.analysis.statistics import mcnemar_exact
from harps.analysis.study_report import seed_blocks


def _trials(arm: dict[int, bool], control: dict[int, bool]) -> pd.DataFrame:
    rows = [{"arm": "human", "seed": s, "captured": c} for s, c in arm.items()]
    rows += [{"arm": "none", "seed": s, "captured": c} for s, c in reversed(control.items())]
    return pd.DataFrame(rows)


def test_each_block_counts_its_own_seeds_paired_by_seed() -> None:
    """Blocks of 4 over seeds 1-10 played by both (seed 11 only by the arm): two blocks, seeds
    9-10 left out, and each block's discordant counts and p are its own."""
    arm = {s: s not in (3,) for s in range(1, 12)}  # misses seed 3
    control = {s: s in (1, 3, 6, 9, 10) for s in range(1, 11)}
    blocks = seed_blocks(_trials(arm, control), "human", "none", 4)
    assert blocks["first_seed"].tolist() == [1, 5]
    assert blocks["last_seed"].tolist() == [4, 8]
    assert blocks["human"].tolist() == [3, 4]
    assert blocks["none"].tolist() == [2, 1]
    # Block 1-4: the arm alone caught 2 and 4, the control alone 3; block 5-8: the arm alone 5, 7, 8.
    assert blocks["only_human"].tolist() == [2, 3]
    assert blocks["only_none"].tolist() == [1, 0]
    assert blocks["mcnemar_p"].tolist() == [mcnemar_exact(2, 1), mcnemar_exact(3, 0)]


def test_the_table_counts_the_blocks_below_the_threshold() -> None:
    arm = dict.fromkeys(range(1, 61), True)
    control = {s: s > 20 for s in range(1, 61)}  # the control misses every seed of the first block
    blocks = seed_blocks(_trials(arm, control), "human", "none", 20)
    assert blocks["only_human"].tolist() == [20, 0, 0]
    text = block_table(blocks, "human", "none", 0.001)
    assert "| 1-20 | 20 | 0 | 20 / 0 | 1.9e-06 |" in text
    assert text.splitlines()[-1] == "p < 0.001 in 1 of 3 blocks; median p 1"


@pytest.mark.parametrize(
    ("arm", "block", "message"),
    [
        ("humans", 2, "no arm 'humans' among the trials (arms: human, none)"),
        ("human", 0, "a block of 0 seeds does not fit the 4 seeds both arms played"),
        ("human", 5, "a block of 5 seeds does not fit the 4 seeds both arms played"),
    ],
)
def test_what_cannot_be_compared_is_named(arm: str, block: int, message: str) -> None:
    trials = _trials(dict.fromkeys(range(4), True), dict.fromkeys(range(4), False))
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        seed_blocks(trials, arm, "none", block)


def test_a_table_without_the_columns_is_refused() -> None:
    with pytest.raises(ValueError, match="lack the column"):
        seed_blocks(pd.DataFrame({"arm": ["human"], "seed": [1]}), "human", "none", 1)


def test_the_script_reads_a_study_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _trials(dict.fromkeys(range(10), True), {s: s % 2 == 0 for s in range(10)}).to_csv(tmp_path / "trials.csv")
    monkeypatch.setattr(sys, "argv", ["seed_blocks.py", str(tmp_path), "--block", "5", "--alpha", "0.05"])
    main()
    out = capsys.readouterr().out
    assert "| 0-4 | 5 | 3 | 2 / 0 | 0.5 |" in out
    assert "| 5-9 | 5 | 2 | 3 / 0 | 0.25 |" in out
    assert out.splitlines()[-1] == "p < 0.05 in 0 of 2 blocks; median p 0.38"
    monkeypatch.setattr(sys, "argv", ["seed_blocks.py", str(tmp_path), "--arm", "operator"])
    with pytest.raises(SystemExit) as stop:
        main()
    assert stop.value.code == 2
    assert "no arm 'operator'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("trials", "control", "message"),
    [
        (_trials({1: True, 2: True}, {1: False, 2: False}), "human", "the arm 'human' is its own control"),
        (
            pd.DataFrame({"arm": ["human", "human", "none"], "seed": [1, 1, 1], "captured": [True, False, True]}),
            "none",
            "arm 'human' played seed 1 more than once",
        ),
        (
            pd.DataFrame({"arm": ["human", "none"], "seed": [1, 1], "captured": [True, None]}),
            "none",
            "arm 'none': 1 trials have no outcome",
        ),
    ],
)
def test_tables_that_cannot_be_paired_are_refused(trials: pd.DataFrame, control: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        seed_blocks(trials, "human", control, 1)


def test_arm_names_need_not_be_identifiers() -> None:
    trials = pd.DataFrame(
        {"arm": ["predictive-alone"] * 2 + ["blind-alone"] * 2, "seed": [1, 2, 1, 2], "captured": [True] * 3 + [False]}
    )
    text = block_table(
        seed_blocks(trials, "predictive-alone", "blind-alone", 2), "predictive-alone", "blind-alone", 0.05
    )
    assert "| 1-2 | 2 | 1 | 1 / 0 | 1 |" in text
