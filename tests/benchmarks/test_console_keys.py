"""The console keys benchmark's pure parts: the comparison of sent lines with logged command rows,
the lines it sends, and its argument refusals (no console is started)."""

from __future__ import annotations

import pytest

from benchmarks.console_keys import (
    MAP_SHORTCUTS,
    PASTE_LINES,
    Row,
    _asking,
    _without,
    command_lines,
    compare,
    main,
    vocabulary,
)


def _accepted(*texts: str) -> list[Row]:
    """Rows accepted a simulated second apart."""
    return [(text, True, float(t)) for t, text in enumerate(texts)]


def _refused(*texts: str, every: float = 1.0) -> list[Row]:
    return [(text, False, t * every) for t, text in enumerate(texts)]


def test_every_line_logged_as_sent_is_intact() -> None:
    sent = ["Cam 1", "Heatmap", "cam 99"]
    tally = compare(sent, [("Cam 1", True, 1.0), ("Heatmap", True, 1.0), ("cam 99", False, 2.0)])
    assert (tally.sent, tally.logged, tally.intact) == (3, 3, 3)
    assert (tally.merged, tally.lost, tally.misrouted, tally.absorbed) == (0, 0, 0, 0)
    assert tally.order_ok


def test_a_row_joining_sent_lines_is_merged_and_its_lines_are_not_lost() -> None:
    tally = compare(["Cam 1", "Cam 2", "Cam 3", "Pause"], _accepted("Cam 1Cam 2Cam 3", "Pause"))
    assert (tally.logged, tally.intact, tally.merged, tally.absorbed, tally.lost) == (2, 1, 1, 3, 0)
    assert tally.misrouted == 0


def test_a_sent_line_with_a_fragment_is_merged_and_the_fragments_line_lost() -> None:
    # the C of "Cam 2" went elsewhere: "am 2" rides on "Cam 1"
    tally = compare(["Cam 1", "Cam 2"], _refused("Cam 1am 2"))
    assert (tally.merged, tally.absorbed, tally.lost, tally.intact, tally.misrouted) == (1, 1, 1, 0, 0)


def test_lines_in_no_row_are_lost() -> None:
    tally = compare(["Cam 1", "Cam 2", "Cam 3"], _accepted("Cam 1"))
    assert (tally.intact, tally.lost, tally.merged, tally.misrouted) == (1, 2, 0, 0)
    assert tally.order_ok


def test_fragments_shortcuts_and_repeats_are_misrouted() -> None:
    sent = ["Cam 1", "Speed 1x"]
    logged = _accepted("Cam 1", "cam 0", "v 120 340") + _refused("Spee") + _accepted("Cam 1")
    tally = compare(sent, logged)
    assert (tally.intact, tally.lost, tally.merged) == (1, 1, 0)
    assert (tally.misrouted, tally.duplicates) == (4, 1)


def test_lines_logged_out_of_order_are_intact_but_not_in_order() -> None:
    tally = compare(["Cam 1", "Cam 2", "Cam 3"], _accepted("Cam 2", "Cam 1", "Cam 3"))
    assert tally.intact == 3
    assert not tally.order_ok


def test_a_refused_line_kept_in_the_input_is_not_counted_again_in_the_rows_that_grow_from_it() -> None:
    """Each burst of three ``y`` merged into one row that stays in the command line (refused):
    the next burst's row repeats it, and only its new ``y``s count."""
    tally = compare(["y"] * 9, _refused("yyy", "yyyyyy", every=20.0))
    assert (tally.merged, tally.absorbed, tally.lost, tally.intact) == (2, 6, 3, 0)


def test_the_same_refused_row_at_once_is_a_resubmission_and_later_a_new_burst() -> None:
    """Three Enter keys read before the first was handled submit ``yyy`` three times: one burst.
    The same row 20 s later is the next burst's."""
    once = [("yyy", False, 10.0), ("yyy", False, 10.0), ("yyy", False, 10.5)]
    assert compare(["y"] * 6, once).absorbed == 3
    again = [*once, ("yyy", False, 30.0)]
    tally = compare(["y"] * 6, again)
    assert (tally.merged, tally.absorbed, tally.lost) == (4, 6, 0)


def test_a_line_cut_where_the_refused_row_ended_is_still_found_whole() -> None:
    """A burst read in two pieces: the first Enter ran on ``Cam 1CA``, the rest was typed after it."""
    tally = compare(["Cam 1", "CAM 1", "Cam 2"], _refused("Cam 1CA", "Cam 1CAM 1Cam 2"))
    assert (tally.absorbed, tally.lost) == (3, 0)


def test_an_accepted_row_is_not_taken_for_a_leftover() -> None:
    tally = compare(["y"] * 3, [("y", True, 5.0), ("yy", False, 5.0)])
    assert (tally.intact, tally.absorbed, tally.lost) == (1, 2, 0)


def test_a_line_absorbed_twice_counts_once() -> None:
    tally = compare(["Cam 1", "Cam 2"], _accepted("Cam 1Cam 2", "Cam 2Cam 1"))
    assert (tally.absorbed, tally.lost, tally.merged) == (2, 0, 2)


def test_nothing_sent_and_nothing_logged() -> None:
    tally = compare([], [])
    assert (tally.sent, tally.logged, tally.lost, tally.misrouted) == (0, 0, 0, 0)
    assert tally.order_ok
    assert compare([], _accepted("Cam 1")).misrouted == 1


def test_setup_lines_are_left_out_once_each() -> None:
    sketch = "sketch Pond 215,330 300,300 330,230 240,190"
    rows = [(sketch, True, 1.0), ("yyy", False, 60.0), (sketch, False, 61.0)]
    assert _without(rows, [sketch]) == rows[1:]


def test_the_lines_sent_are_distinct_none_inside_another_and_none_a_map_shortcut() -> None:
    lines = command_lines(PASTE_LINES)
    every = [line for kind in vocabulary().values() for line in kind]
    assert len(set(lines)) == PASTE_LINES
    assert len(set(every)) == len(every)
    assert not [(a, b) for a in every for b in every if a != b and a in b]
    assert not MAP_SHORTCUTS & set(every)
    assert lines.index("Pause") + 1 == lines.index("Resume")


def test_the_question_markers_on_screen() -> None:
    asking = b" HARPS  valley  t   57 s  running 1x  keys: COMMAND  QUESTI\xe2\x80\xa6\r"
    idle = b" HARPS  valley  t   58 s  running 1x  keys: COMMAND         \r"
    assert _asking(asking) is True
    assert _asking(idle) is False
    assert _asking(asking + idle) is False
    assert _asking(b"No question pending.ROBOT ASKS: Is the target on a road?") is True
    assert _asking(b"nothing here") is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--sizes", "120"], "argument --sizes: expected terminal sizes COLUMNSxROWS"),
        (["--sizes", "120x40,30x10"], "argument --sizes: expected terminal sizes"),
        (["--sizes", "axb"], "argument --sizes: expected terminal sizes"),
        (["--scenarios", "paste,typo"], "argument --scenarios: expected scenarios among paste, type, answer"),
        (["--seed", "-1"], "argument --seed: expected a whole number of at least 0"),
        (["--keep-logs", "/nonexistent/logs"], "argument --keep-logs: expected an existing folder"),
        (["--json", "extra"], "unrecognized arguments: extra"),
    ],
)
def test_a_bad_argument_is_refused_in_one_line(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert message in err.splitlines()[0]
    assert len(err.splitlines()) == 2  # the error, and where the help is
