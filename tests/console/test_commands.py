"""The console's command language: every command parses, every mistake says what to type."""

from __future__ import annotations

import pytest

from harps.console.commands import (
    AnswerCommand,
    CameraCommand,
    CancelCommand,
    ClockCommand,
    CommandError,
    DoneCommand,
    SketchCommand,
    StatementCommand,
    UndoCommand,
    VertexCommand,
    ViewCommand,
    complete,
    parse_command,
)
from harps.core.domain.sensors import NO, NULL, YES

LABELS = ("Pond", "Big Rock")


def parse(text: str):
    return parse_command(text, LABELS, cameras=7)


def test_sketch_in_one_line_with_and_without_metadata() -> None:
    assert parse("sketch Pond 120,340 180,360 200,300") == SketchCommand(
        "Pond", ((120.0, 340.0), (180.0, 360.0), (200.0, 300.0)), None
    )
    cmd = parse("sketch Big Lake (10,20) 30,40 50,10 speed=0.25")
    assert cmd == SketchCommand("Big Lake", ((10.0, 20.0), (30.0, 40.0), (50.0, 10.0)), 0.25)
    assert parse("sketch Marsh 1,1 9,1 5,9 impassable").speed_factor == 0.0


def test_a_space_after_the_comma_is_still_a_vertex() -> None:
    assert parse("sketch Pond 150, 300 200 ,300 250 , 200") == SketchCommand(
        "Pond", ((150.0, 300.0), (200.0, 300.0), (250.0, 200.0)), None
    )


def test_vertex_done_undo_cancel() -> None:
    assert parse("v 120 340") == VertexCommand(120.0, 340.0)
    assert parse("v 120,340") == VertexCommand(120.0, 340.0)
    assert parse("done Big Rock slow") == DoneCommand("Big Rock", 0.5)
    assert parse("done Pond") == DoneCommand("Pond", None)
    assert parse("undo") == UndoCommand()
    assert parse("cancel") == CancelCommand()


def test_statements_answers_cameras_clock_and_views() -> None:
    cmd = parse("Target is not north of big rock")
    assert isinstance(cmd, StatementCommand)
    assert (cmd.statement.relation, cmd.statement.label, cmd.statement.negated) == ("north", "Big Rock", True)
    assert parse("target is on the road").statement.relation == "road"
    assert [parse(w).answer for w in ("y", "YES", "n", "no", "d", "don't know")] == [YES, YES, NO, NO, NULL, NULL]
    assert parse("cam 0") == CameraCommand(0)
    assert parse("camera 7") == CameraCommand(7)
    assert parse("pause") == ClockCommand("pause")
    assert parse("resume") == ClockCommand("resume")
    assert parse("speed 4") == ClockCommand("speed", 4.0)
    assert parse("speed 0.5x") == ClockCommand("speed", 0.5)
    assert parse("heatmap") == ViewCommand("heatmap")
    assert parse("?") == ViewCommand("help")
    assert isinstance(parse("  Y "), AnswerCommand)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "type a command"),
        ("sketch Pond", "a label then vertices"),
        ("sketch 1,2 3,4 5,6", "a label then vertices"),
        ("sketch Pond 1,2 3,4", "at least 3 vertices, got 2"),
        ("sketch Pond 1,2 3,4 5,6 muddy", "unknown sketch metadata 'muddy'"),
        ("sketch Pond 1,2 3,4 5,6 slow wet", "only one of slow"),
        ("v 12", "'v X Y'"),
        ("v a b", "expected a number"),
        ("done", "name the landmark"),
        ("target is nrth of Pond", "did you mean: north"),
        ("target is north of Pnd", "Pond"),
        ("cam 8", "no camera 8: the scenario has cameras 1 to 7"),
        ("cam x", "which camera"),
        ("speed 0", "above 0"),
        ("speed 1000", "at most 64"),
        ("speed nan", "expected a number, got 'nan'"),
        ("v inf 3", "expected a number, got 'inf'"),
        ("v 1_000 3", "expected a number, got '1_000'"),
        ("v 1e999 3", "expected a finite number"),
        ("sketch Pond 1e999,1 2,2 3,3", "expected a finite number"),
        ("pause now", "takes nothing after it"),
        ("cam ²", "which camera"),
        ("cam " + "9" * 3000, "which camera"),
        ("cam " + "9" * 5000, "at most 4,000"),
        ("sketch Pond 150;300 200,300 250,200", "'150;300' is not a vertex"),
        ("sketch Pond 1..2,20 30,40 50,10", "'1..2,20' is not a vertex"),
        ("skech Pond 1,1 2,2 3,1", "unknown command 'skech'; did you mean 'sketch'?"),
        ("on the river", "a statement starts with 'target is', e.g. 'target is on the river'"),
        ("xyzzy", "unknown command 'xyzzy' ('help' lists them all)"),
        ("target is north of Pond and east of big Rock", "one statement at a time: say 'target is north of Pond'"),
        ("target is north of Zebra", "no sketch called 'Zebra'; the sketches are"),
    ],
)
def test_mistakes_say_what_to_type(text: str, message: str) -> None:
    with pytest.raises(CommandError) as err:
        parse(text)
    assert message in str(err.value)


def test_numbers_read_the_same_in_vertices_sketches_and_speeds() -> None:
    assert parse("v 1e3 5.") == VertexCommand(1000.0, 5.0)
    assert parse("sketch Pond 1e2,1 2.,2 .5,3").points == ((100.0, 1.0), (2.0, 2.0), (0.5, 3.0))
    assert parse("speed 2e0") == ClockCommand("speed", 2.0)


def test_completion_of_commands_relations_and_labels() -> None:
    assert complete("sk", LABELS) == "sketch"
    assert complete("target is nor", LABELS) == "target is north of"
    assert complete("target is not so", LABELS) == "target is not south of"
    assert complete("Target is north of bi", LABELS) == "Target is north of big Rock"  # keeps what was typed
    assert complete("done Po", LABELS) is None  # done needs a new label: offering a taken one misleads
    assert complete("target is on", LABELS) == "target is on the road"
    assert complete("zzz", LABELS) is None
    assert complete("", LABELS) is None


def test_places_are_named_by_region_part_or_the_valleys_compass() -> None:
    from harps.console.places import place_name
    from harps.core.domain.scenario import load_scenario

    scenario = load_scenario("default")
    assert place_name(scenario, 935.0, 710.0) == "in the Pond"  # the middle of a small region
    town = next(r for r in scenario.regions if r.name == "Town")
    xs, ys = zip(*town.polygon, strict=True)
    assert place_name(scenario, max(xs) - 5.0, max(ys) - 5.0) == "in the Town's north-east"
    names = {place_name(scenario, float(x), float(y)) for x, y in scenario.roads.nodes}
    assert len(names) >= 30  # most intersections get a name of their own


def test_no_after_target_is_completes_to_not_and_speed_bounds_read_alike() -> None:
    assert complete("target is no", ()) == "target is not "
    assert complete("target is not no", ()) == "target is not north of"
    with pytest.raises(CommandError, match="above 0 and at most 64") as missing:
        parse("speed")
    with pytest.raises(CommandError, match="above 0 and at most 64") as too_fast:
        parse("speed 100")
    assert "e.g. 'speed 2'" in str(missing.value)
    assert "got 100" in str(too_fast.value)
