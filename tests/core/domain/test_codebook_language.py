"""Codebook versioning and questions; the statement language; scenario files and their errors."""

from __future__ import annotations

import contextlib
import re
import string
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harps.core.domain.codebook import (
    Codebook,
    Question,
    check_label,
    make_sketch,
    parse_speed,
)
from harps.core.domain.scenario import load_scenario
from harps.core.domain.statements import Statement, parse_statement
from harps.core.errors import ConfigError, SketchError, StatementError

SC = load_scenario("small")
SQUARE = np.array([[100.0, 100.0], [150.0, 100.0], [150.0, 150.0], [100.0, 150.0]])


def sketch(label: str, offset: float = 0.0):
    return make_sketch(label, SQUARE + offset, SC.sketch, SC.area)


def test_codebook_versions_and_case_insensitive_labels() -> None:
    a = Codebook()
    b = a.add(sketch("Pond"))
    c = b.add(sketch("Barn", 100))
    assert (a.version, b.version, c.version) == (0, 1, 2)
    assert a.sketches == ()
    assert len(b.sketches) == 1
    with pytest.raises(SketchError, match="exists already"):
        c.add(sketch("pOND", 50))
    assert c.find("barn") is c.sketches[1]
    assert c.find("Cow") is None


def test_questions_are_mode_then_relations_by_sketch_and_stable() -> None:
    b = Codebook().add(sketch("Pond"))
    qs = b.questions()
    assert qs[0] == Question("road")
    assert qs[0].render() == "Is the target on a road?"
    assert [q.render() for q in qs[1:]] == [
        "Is the target inside Pond?",
        "Is the target near Pond?",
        "Is the target North of Pond?",
        "Is the target South of Pond?",
        "Is the target East of Pond?",
        "Is the target West of Pond?",
    ]
    c = b.add(sketch("Barn", 100))
    assert c.questions()[: len(qs)] == qs  # adding a sketch renumbers nothing
    assert c.question_id(Question("north", "barn")) == 7 + 2


@pytest.mark.parametrize("bad", ["", "   ", "...", "Pond.", "of Mice", "x" * 41, "a\tb\x07"])
def test_bad_labels_are_refused(bad: str) -> None:
    with pytest.raises(SketchError):
        check_label(bad)


@pytest.mark.parametrize(
    ("bad", "code"),
    [("Weir\x9b31m", "U+009B"), ("Mill\x1b]0;x", "U+001B"), ("Lake\u202eX", "U+202E"), ("a\x7fb", "U+007F")],
)
def test_a_label_with_a_control_character_is_refused_naming_it(bad: str, code: str) -> None:
    with pytest.raises(SketchError, match=rf"contains {re.escape(code)}, a control .*: type the name again without it"):
        check_label(bad)


def test_labels_in_any_script_are_kept() -> None:
    assert [check_label(label) for label in ("Café", "橋", "Teich 池 🙂")] == ["Café", "橋", "Teich 池 🙂"]


def test_speed_metadata() -> None:
    assert (parse_speed("slow"), parse_speed("FAST"), parse_speed("impassable")) == (0.5, 1.5, 0.0)
    assert parse_speed("speed=0.7") == 0.7
    assert parse_speed("normal") is None
    for bad in ("quick", "speed=9", "speed=-1"):
        with pytest.raises(SketchError, match="slow, fast, impassable|too fast"):
            parse_speed(bad)


LABELS = ("Pond", "Big Woods", "Old Mill")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Target is north of Pond", Statement("north", "Pond")),
        ("target is N pond", Statement("north", "Pond")),
        ("The target is to the west of big woods.", Statement("west", "Big Woods")),
        ("Target is not probably inside Old Mill", Statement("inside", "Old Mill", negated=True, hedged=True)),
        ("Target is probably not in Pond", Statement("inside", "Pond", negated=True, hedged=True)),
        ("Target isn't close to pond", Statement("near", "Pond", negated=True)),
        ("TARGET IS E OF POND", Statement("east", "Pond")),
        ("Target is on the road", Statement("road", None)),
        ("Target is off road", Statement("road", None, negated=True)),
        ("Target is not off the road", Statement("road", None)),
        ("Target is probably on foot", Statement("road", None, negated=True, hedged=True)),
    ],
)
def test_statement_aliases(text: str, expected: Statement) -> None:
    assert parse_statement(text, LABELS) == expected


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("Target is north of Pnd", "nearest: Pond"),
        ("Target is nrth of Pond", "did you mean: north"),
        ("Target is inside", "name a sketch"),
        ("It is north of Pond", "starts with 'Target is'"),
        ("Target north of Pond", "expected 'is'"),
        ("Target is not not north of Pond", "twice"),
    ],
)
def test_statement_errors_say_what_is_valid(text: str, message: str) -> None:
    with pytest.raises(StatementError, match=message):
        parse_statement(text, LABELS)


label_text = st.text(alphabet=string.ascii_letters + string.digits + " '-&[]", min_size=1, max_size=20)


@st.composite
def statements(draw):
    label = draw(label_text)
    try:
        label = check_label(label)
    except SketchError:
        label = "Pond"
    relation = draw(st.sampled_from(["inside", "near", "north", "south", "east", "west", "road"]))
    return Statement(relation, None if relation == "road" else label, draw(st.booleans()), draw(st.booleans()))


@settings(max_examples=300, deadline=None)
@given(statements())
def test_render_then_parse_round_trips(statement: Statement) -> None:
    labels = () if statement.label is None else (statement.label,)
    assert parse_statement(statement.render(), labels) == statement


@settings(max_examples=500, deadline=None)
@given(st.text(max_size=60), st.lists(label_text, max_size=3))
def test_random_text_raises_only_the_parse_error(text: str, labels: list[str]) -> None:
    with contextlib.suppress(StatementError):
        parse_statement(text, labels)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.sampled_from(
            [
                "target",
                "is",
                "not",
                "probably",
                "north",
                "of",
                "in",
                "near",
                "to",
                "the",
                "road",
                "on",
                "off",
                "Pond",
                "n",
                "close",
                "isn't",
                ".",
            ]
        ),
        max_size=8,
    )
)
def test_grammar_words_in_any_order_raise_only_the_parse_error(words: list[str]) -> None:
    with contextlib.suppress(StatementError):
        parse_statement(" ".join(words), ["Pond"])


def test_embedded_scenarios_meet_the_brief() -> None:
    default = load_scenario()
    assert (default.area.width, default.area.height) == (1000.0, 1000.0)
    assert 40 <= len(default.roads.nodes) <= 60
    kinds = {r.kind for r in default.regions}
    assert {"farm", "neighbourhood", "town", "mountains", "hills", "plains", "river", "woods"} <= kinds
    assert kinds & {"lake", "pond"}
    assert len(default.cameras) == 7
    river = default.region("River")
    from shapely.geometry import LineString, Polygon

    bridges = [
        e
        for e in default.roads.edges
        if LineString([default.roads.nodes[e[0]], default.roads.nodes[e[1]]]).intersects(Polygon(river.polygon))
    ]
    assert len(bridges) >= 2
    assert len(load_scenario("small").roads.nodes) == 9


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "broken.toml"
    path.write_text(text)
    return path


SMALL_TEXT = (resources.files("harps.core.domain") / "scenarios" / "small.toml").read_text()


@pytest.mark.parametrize(
    ("edit", "key", "message"),
    [
        (
            lambda t: t.replace("[drone]\nstart_node = 0", "[drone]\nstart_node = 99"),
            "drone.start_node",
            "does not exist",
        ),
        (lambda t: t.replace("[0, 1], [1, 2],", "[0, 1], [1, 77],"), "roads.edges[1]", "node 77 does not exist"),
        (lambda t: t.replace("[target]\n", "[target]\nsped = 3\n"), "target.sped", "unknown key"),
        (lambda t: t.replace("foot_speed = 0.0", 'foot_speed = "slow"'), "regions[0].foot_speed", "expected a number"),
        (lambda t: t.replace("[350, 350],\n]", "[350, 350], [390, 390],\n]"), "roads.edges", "not connected"),
        (lambda t: t.replace('name = "Woods"', 'name = "pond"'), "regions[1].name", "used twice"),
        (
            lambda t: t.replace(
                "[[90, 240], [160, 240], [160, 310], [90, 310]]", "[[90, 240], [160, 310], [160, 240], [90, 310]]"
            ),
            "regions[0].polygon",
            "crosses itself",
        ),
        (lambda t: t + "\n[sensor]\naccuracy = 1.5\n", "sensor.accuracy", "between"),
        (lambda t: t + "\n[human]\naccuracy = 0.7\n", "human.accuracy", "no longer read"),  # the robot's: assumed_
        (lambda t: t + "\n[human]\navailability = 0.7\n", "human.availability", "assumed_availability"),
        (lambda t: t.replace("[area]", "[area"), "", "not valid TOML"),
    ],
)
def test_broken_scenarios_name_file_key_and_expectation(tmp_path: Path, edit, key: str, message: str) -> None:
    path = write(tmp_path, edit(SMALL_TEXT))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    text = str(info.value)
    assert text.startswith(str(path))
    assert key in text
    assert message in text


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "nope.toml")


def test_statements_about_what_a_camera_shows_and_about_a_point_round_trip() -> None:
    from harps.core.domain.codebook import Question, reference_outline
    from harps.core.domain.scenario import load_scenario

    cases = {
        "target is seen by cam 3": ("inside", "cam 3", False, False, "Target is seen by cam 3"),
        "Target isn't visible in camera 12": ("inside", "cam 12", True, False, "Target is not seen by cam 12"),
        "target is probably in view of cam 1": ("inside", "cam 1", False, True, "Target is probably seen by cam 1"),
        "target is near 430, 210.5": ("inside", "430,210.5", False, False, "Target is near 430,210.5"),
    }
    for text, (relation, label, negated, hedged, rendered) in cases.items():
        s = parse_statement(text, ())
        assert (s.relation, s.label, s.negated, s.hedged) == (relation, label, negated, hedged)
        assert s.render() == rendered
        assert parse_statement(rendered, ()) == s
    assert Question("inside", "cam 3").render() == "Is the target seen by cam 3?"
    assert Question("inside", "430,210").render() == "Is the target near 430,210?"
    assert parse_statement("target is near Pond", ("Pond",)).relation == "near"  # a sketch label as before
    scenario = load_scenario("default")
    disc = reference_outline("430,210", scenario.area, scenario.cameras)
    assert disc is not None
    points, source = disc
    assert source == "point"
    assert np.allclose(np.hypot(points[:, 0] - 430, points[:, 1] - 210), 75.0)
    sector = reference_outline("cam 1", scenario.area, scenario.cameras)
    assert sector is not None
    view, source = sector
    assert source == "camera"
    assert tuple(view[0]) == scenario.cameras[0].position
    assert reference_outline("Pond", scenario.area, scenario.cameras) is None
