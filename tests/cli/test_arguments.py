"""The argument types shared by the command line and the benchmarks: what they accept and what they say."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from harps.cli.arguments import field_changes, output_file, seed_range, seed_text, simulations
from harps.core.pomdp.pomcp import PlannerConfig


def test_a_seed_range_is_first_to_last_inclusive() -> None:
    assert seed_range("601-640") == range(601, 641)
    assert seed_range("7") == range(7, 8)
    assert seed_range("0-0") == range(0, 1)
    assert seed_text(seed_range("601-640")) == "601-640"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("abc", "expected seeds as first-last"),
        ("1-x", "expected seeds as first-last"),
        ("-5", "expected seeds as first-last"),
        ("-1-3", "expected seeds as first-last"),
        ("5-1", "0 <= first <= last, got '5-1'"),
    ],
)
def test_a_bad_seed_range_says_what_was_expected(text: str, message: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        seed_range(text)


def test_an_output_file_is_checked_before_the_work(tmp_path: Path) -> None:
    assert output_file(str(tmp_path / "x.json")) == str(tmp_path / "x.json")
    with pytest.raises(argparse.ArgumentTypeError, match="does not exist"):
        output_file(str(tmp_path / "missing" / "x.json"))
    with pytest.raises(argparse.ArgumentTypeError, match="is a folder"):
        output_file(str(tmp_path))
    assert not (tmp_path / "x.json").exists()  # checking writes nothing


def test_simulations_are_bounded() -> None:
    assert simulations("1000000") == 1_000_000
    for text in ("0", "1000001", "2.5"):
        with pytest.raises(argparse.ArgumentTypeError, match="from 1 to 1,000,000"):
            simulations(text)


def test_field_changes_take_each_fields_own_type() -> None:
    changes = field_changes(
        ["simulations=4000", "default_z=3", "backup=max", "time_limit_s=null", "root_sweep=true"],
        PlannerConfig,
    )
    assert changes == {
        "simulations": 4000,
        "default_z": 3,
        "backup": "max",
        "time_limit_s": None,
        "root_sweep": True,
    }
    assert PlannerConfig(**changes).default_z == 3.0


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("simulations=2.5", "simulations takes int or None, got '2.5'"),
        ("simulations=true", "simulations takes int or None"),
        ("simulations=abc", "simulations takes int or None"),
        ("default_z=nan", "default_z takes float"),
        ("backup=foo", "backup takes one of mean, max, got 'foo'"),
        ("root_sweep=1", "root_sweep takes bool"),
        ("simulations", "give FIELD=VALUE"),
        ("default_z=", "give FIELD=VALUE"),
        ("nonsense=1", "no PlannerConfig field 'nonsense' (fields: action_selection"),
    ],
)
def test_a_bad_field_change_says_what_the_field_takes(item: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        field_changes([item], PlannerConfig)
