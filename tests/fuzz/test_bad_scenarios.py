"""Deliberately broken scenario files: each is refused in one line naming the file and the key,
with exit 2, and never crashes later (in the dynamics, the softmax or the console)."""

from __future__ import annotations

import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.core.domain.scenario import load_scenario
from harps.core.errors import ConfigError
from tests.support.fuzz_budget import examples
from tests.support.outcomes import returned_or_raised

DEFAULT = (resources.files("harps.core.domain") / "scenarios" / "default.toml").read_text()


def _edit(old: str, new: str) -> str:
    assert old in DEFAULT, old
    return DEFAULT.replace(old, new, 1)


BROKEN: list[tuple[str, str | bytes, str, str]] = [
    # (case, file text or bytes, the key the message names, words it must contain)
    ("start distance beyond the map", _edit("min_start_distance_m = 300.0", "min_start_distance_m = 5000.0"),
     "target.min_start_distance_m", "at most"),
    ("negative start distance", _edit("min_start_distance_m = 300.0", "min_start_distance_m = -1.0"),
     "target.min_start_distance_m", "at least 0"),
    ("huge near margin", _edit("near_margin = 0.5", "near_margin = 1e308"), "sketch.near_margin", "(0, 10]"),
    ("huge steepness", _edit("steepness = 10.0", "steepness = 1e300"), "sketch.steepness", "(0, 1000]"),
    ("zero sketch area", _edit("min_area_m2 = 25.0", "min_area_m2 = 0"), "sketch.min_area_m2", "at least 1"),
    ("unknown colour", _edit('color = "grey70"', 'color = "notacolour"'), "regions[0].color", "colour"),
    ("markup as colour", _edit('color = "grey70"', 'color = "[bold]"'), "regions[0].color", "colour"),
    ("invisible texture", _edit('texture = "#"', 'texture = "\\u0007"'), "regions[0].texture", "visible"),
    ("escape in a camera name", _edit('name = "Town north"', 'name = "Town\\u001b]0;pwned\\u0007"'),
     "cameras[0].name", "U+001B"),
    ("C1 in a region name", _edit('name = "Town"', 'name = "Town\\u009b2J"'), "regions[0].name", "U+009B"),
    ("escape in the scenario name", _edit('name = "valley"', 'name = "valley\\u001b[2J"'), "name", "U+001B"),
    ("certain operator", _edit("assumed_accuracy = 0.9", "assumed_accuracy = 1.0"), "human.assumed_accuracy",
     "0.01 and 0.99"),
    ("operator never wrong the other way", _edit("assumed_availability = 0.9", "assumed_availability = 0.0"),
     "human.assumed_availability", "0.01 and 0.99"),
    ("no reference scale", _edit("reference_scale_m = 50.0", "reference_scale_m = 0.0"), "human.reference_scale_m",
     "at least 1 m"),
    ("a NaN reference scale", _edit("reference_scale_m = 50.0", "reference_scale_m = nan"),
     "human.reference_scale_m", "finite number"),
    ("reference share above 1", _edit("reference_any = 0.2", "reference_any = 1.5"), "human.reference_any",
     "a probability"),
    ("no share naming any landmark", _edit("reference_any = 0.2", "reference_any = 0.0"), "human.reference_any",
     "between 0.01 and 1"),
    ("not UTF-8", b'name = "\xff\xfe"\n', "", "not UTF-8"),
    ("binary", bytes(range(256)) * 4, "", "not UTF-8"),
    ("not TOML", "name = = 3\n", "", "not valid TOML"),
    ("a number as text", _edit("width = 1000.0", 'width = "wide"'), "area.width", "number"),
    ("an unknown key", _edit("capture_m = 75.0", "capture_m = 75.0\ncapture_metres = 70.0"), "sensor", "capture"),
]  # fmt: skip


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / (re.sub(r"\W+", "-", name) + ".toml")
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


@pytest.mark.parametrize(("case", "content", "key", "words"), BROKEN, ids=[b[0] for b in BROKEN])
def test_a_broken_scenario_is_refused_in_one_line_naming_file_and_key(
    tmp_path: Path, capsys, case: str, content: str | bytes, key: str, words: str
) -> None:
    path = _write(tmp_path, case, content)
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    assert caught.value.source == str(path)
    assert caught.value.key.startswith(key)
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path / "x.mcap")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert str(path) in err, err
    assert words in err, err
    assert "\x1b" not in err
    assert "\x9b" not in err
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/null", "."])
def test_only_regular_files_are_read_as_scenarios(target: str, capsys) -> None:
    with pytest.raises(ConfigError, match="regular file|folder"):
        load_scenario(target)


def test_an_oversized_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    path = tmp_path / "big.toml"
    with path.open("wb") as f:
        f.truncate(50_000_000)  # sparse: no disk used
    with pytest.raises(ConfigError, match="at most"):
        load_scenario(path)


def test_the_command_line_refuses_a_broken_scenario_with_exit_2(tmp_path: Path) -> None:
    """The same refusal from a real process: one line on stderr, no traceback."""
    path = _write(tmp_path, "colour", BROKEN[5][1])
    proc = subprocess.run(
        [sys.executable, "-m", "harps", "sim", "--scenario", str(path), "--out", str(tmp_path / "x.mcap")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == EXIT_USAGE
    assert proc.stderr.count("\n") == 1
    assert "regions[0].color" in proc.stderr
    assert "Traceback" not in proc.stderr


_VALUE = re.compile(r"^(\w+) = (.+)$", re.MULTILINE)
_JUNK = ("0", "-1", "1e308", "-1e308", "nan", "inf", '""', '"x"', "true", "[]", "[1]", "{}", "0.5", "1e-300", "3")


def mutated_scenarios(n: int, seed: int) -> list[str]:
    """``n`` copies of the default scenario, each with 1-3 values replaced by junk of any type."""
    rng = np.random.default_rng(seed)
    spans = [m.span(2) for m in _VALUE.finditer(DEFAULT)]
    out = []
    for _ in range(n):
        text = DEFAULT
        for k in sorted(rng.choice(len(spans), size=int(rng.integers(1, 4)), replace=False), reverse=True):
            a, b = spans[k]
            text = text[:a] + str(rng.choice(_JUNK)) + text[b:]
        out.append(text)
    return out


def test_randomly_broken_scenarios_load_or_are_refused_as_config_errors(tmp_path: Path) -> None:
    """Nothing but a ConfigError escapes the loader, and what it accepts can start a trial's model."""
    from harps.core.domain.codebook import Codebook
    from harps.core.domain.model import HarpsModel

    refused = accepted = 0
    path = tmp_path / "mutant.toml"
    for text in mutated_scenarios(examples(150), seed=2):
        path.write_text(text)
        scenario = returned_or_raised(ConfigError, load_scenario, path)
        if isinstance(scenario, ConfigError):
            refused += 1
            assert str(scenario).startswith(str(path))
            assert "\n" not in str(scenario)
            continue
        accepted += 1
        model = HarpsModel(scenario, Codebook())
        states = model.sample_initial(200, np.random.default_rng(0))
        assert np.all(np.isfinite(states))
    assert refused > 0
    assert accepted > 0
