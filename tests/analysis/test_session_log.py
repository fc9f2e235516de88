"""load_session: the frames and their keys, dtypes and index; cut files; files that are not session logs."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.writer import Writer

from harps.analysis.session_log import TOP_ACTIONS_KEY, SessionLogError, frame_key, load_session
from harps.core.errors import HarpsError
from harps.core.mission.events import EVENT_TYPES, AnswerGiven
from harps.core.mission.recording import Recorder
from tests.support.mcap_summary import summary_of
from tests.support.session_logs import (
    METADATA,
    START_NS,
    long_events,
    trial_events,
    write_events,
    write_trial,
)

TOPIC_KEYS = {frame_key(kind.TOPIC) for kind in EVENT_TYPES} | {"log", "session", TOP_ACTIONS_KEY}


@pytest.fixture(scope="module")
def trial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    return load_session(write_trial(tmp_path_factory.mktemp("trial") / "trial-7.mcap"))


def test_every_topic_has_a_frame_keyed_without_the_leading_slash(trial) -> None:
    assert set(trial) == TOPIC_KEYS
    assert "harps/drone" in trial
    assert "harps/trial/end" in trial
    assert "belief/grid" in trial
    assert "drone/fix" not in trial
    assert "scene" not in trial


def test_frames_are_indexed_by_simulated_time_with_a_session_column(trial) -> None:
    for key, frame in trial.items():
        if key == "session":
            continue
        assert frame.index.name == "t", key
        assert frame.index.dtype == np.float64, key
        assert (frame["session"] == "trial-7").all(), key
        assert frame.attrs == {"session": "trial-7", "cut": False}, key
    drone = trial["harps/drone"]
    assert len(drone) == 42
    assert drone.index[0] == 1.0
    assert drone.index[-1] == 42.0
    assert drone.index.is_monotonic_increasing


def test_columns_get_the_schema_dtypes_and_lists_stay_lists(trial) -> None:
    drone = trial["harps/drone"]
    # x and y were written as ints; the schema says number
    assert drone["x"].dtype == np.float64
    assert drone["destination"].dtype == np.int64
    assert drone.loc[3.0, "x"] == 30.0
    end = trial["harps/trial/end"]
    assert end["captured"].dtype == bool
    assert end["time_to_capture_s"].dtype == np.float64
    answers = trial["harps/answer"]
    assert "label_probabilities" not in answers  # named columns instead of a list in implicit order
    first = answers.iloc[0]
    assert [first[f"p_{r}"] for r in ("inside", "near", "north", "south", "east", "west")] == [
        0.1, 0.3, 0.6, 0.0, 0.2, 0.1
    ]  # fmt: skip
    assert list(answers["answer"]) == ["yes", "no", "no_answer", "yes"]
    sketch = trial["harps/sketch"]
    assert list(sketch["label"]) == ["Pond", "Barn"]
    assert np.isnan(sketch["speed_factor"].iloc[0])
    assert sketch["speed_factor"].iloc[1] == 0.5
    assert isinstance(sketch["vertices"].iloc[1], list)
    assert len(sketch["vertices"].iloc[1]) == 8
    assert trial["harps/decision"]["offered"].iloc[1] == [0, 1]


def test_closed_sets_are_categoricals_and_an_old_null_answer_reads_as_no_answer(trial) -> None:
    answers = trial["harps/answer"]
    assert isinstance(answers["answer"].dtype, pd.CategoricalDtype)
    assert list(answers["answer"].cat.categories) == [
        "yes",
        "no",
        "dont_know",
        "no_answer",
        "unavailable",
        "closed_by_capture",
        "closed_by_timeout",
        "closed_by_stop",
        "closed_by_removal",
    ]
    assert isinstance(answers["relation"].dtype, pd.CategoricalDtype)
    assert isinstance(trial["harps/belief"]["update"].dtype, pd.CategoricalDtype)
    assert answers["answer"].value_counts()["no_answer"] == 1


def test_every_frame_has_a_log_time_on_the_logs_clock_so_resample_works(trial) -> None:
    start = int(trial["session"]["start_ns"].iloc[0])
    for key, frame in trial.items():
        if key == "session":
            continue
        assert str(frame["log_time"].dtype) == "datetime64[ns, UTC]", key
        expected = pd.to_datetime(start + np.round(frame.index.to_numpy() * 1e9).astype("int64"), unit="ns", utc=True)
        assert (frame["log_time"].to_numpy() == expected.to_numpy()).all(), key
    per_10s = trial["harps/drone"].resample("10s", on="log_time")["x"].mean()
    assert len(per_10s) == 5  # 42 simulated seconds in 10 s bins


def test_the_ranked_actions_are_a_frame_of_their_own(trial) -> None:
    top = trial[TOP_ACTIONS_KEY]
    assert list(top.columns[:5]) == ["decision", "rank", "action", "value", "visits"]
    first = top.iloc[0]
    assert (first["decision"], first["rank"], first["action"], first["value"], first["visits"]) == (
        0, 1, "fly to 1", 2.5, 60
    )  # fmt: skip
    assert top["visits"].dtype == np.int64
    assert top["value"].dtype == np.float64


def test_the_grid_is_decoded_to_arrays_rows_from_the_south(trial) -> None:
    grid = trial["belief/grid"]
    assert list(grid.index) == [0.0, 20.0]
    row = grid.iloc[0]
    assert (row["columns"], row["rows"], row["cell_m"]) == (2, 2, 500.0)
    probs = row["probabilities"]
    assert probs.shape == (2, 2)
    assert probs.dtype == np.float32
    np.testing.assert_allclose(probs, [[0.1, 0.2], [0.3, 0.4]], rtol=1e-6)  # row 0 = the south edge


def test_the_session_row_parses_the_metadata(trial) -> None:
    meta = trial["session"]
    assert len(meta) == 1
    row = meta.iloc[0]
    assert row["session"] == "trial-7"
    assert row["file"].endswith("trial-7.mcap")
    assert not row["cut"]
    assert not row["truncated"]
    assert row["ended"]
    assert row["footer"]
    assert row["cut_reason"] == ""
    assert row["seed"] == 7
    assert row["start_ns"] == START_NS
    assert row["config"] == {"simulations": 100, "grid_cells": 2}
    assert row["versions"] == {"python": "3"}
    assert (row["scenario"], row["mode"], row["human"], row["planner"]) == ("default", "both", "sim", "predictive")
    assert row["last_t"] == 42.0
    assert row["skipped_messages"] == 0
    assert "/drone/fix" in row["topics"]
    assert "/harps/answer" in row["topics"]


def test_log_lines_are_flat(trial) -> None:
    log = trial["log"]
    assert {"level", "message", "name"} <= set(log.columns)
    assert log["message"].iloc[-1].startswith("trial ended: capture")


def _chunk_end_t(full: Path, readable_bytes: int) -> float:
    """The latest simulated time in the chunks of ``full`` that lie wholly within its first ``readable_bytes``."""
    chunks = summary_of(full).chunk_indexes
    ends = [c.message_end_time for c in chunks if c.chunk_start_offset + c.chunk_length <= readable_bytes]
    return (max(ends) - START_NS) / 1e9


def test_a_file_truncated_to_60_percent_reads_every_whole_chunk(tmp_path: Path) -> None:
    full = write_events(tmp_path / "full.mcap", long_events(400))
    data = full.read_bytes()
    chunks = summary_of(full).chunk_indexes
    # the cut goes through the middle of the chunk at 60% of the file (not its message index after it)
    straddling = next(c for c in chunks if c.chunk_start_offset + c.chunk_length > 0.6 * len(data))
    at = straddling.chunk_start_offset + straddling.chunk_length // 2
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:at])
    frames = load_session(cut)
    row = frames["session"].iloc[0]
    assert row["cut"]
    assert row["truncated"]
    assert not row["ended"]
    assert not row["footer"]
    assert not row["damaged"]
    assert "ends inside a record" in row["cut_reason"]
    assert frames["harps/drone"].attrs["cut"] is True
    assert len(frames["harps/trial/end"]) == 0
    expected = _chunk_end_t(full, at)
    assert frames["harps/drone"].index.max() == expected
    # only the chunk the cut falls in is lost: the data resumes there, one simulated second on
    assert (straddling.message_start_time - START_NS) / 1e9 in (expected, expected + 1.0)
    assert expected > 100.0


@pytest.mark.parametrize("whole", ["magic", "chunk"])
def test_a_file_cut_between_records_says_so(tmp_path: Path, whole: str) -> None:
    full = write_events(tmp_path / "full.mcap", long_events(400))
    data = full.read_bytes()
    chunks = summary_of(full).chunk_indexes
    # the end of the magic, or of a chunk and the message index after it (the next chunk's start)
    at = 8 if whole == "magic" else chunks[len(chunks) // 2].chunk_start_offset
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:at])
    row = load_session(cut)["session"].iloc[0]
    assert row["cut"]
    assert not row["damaged"]
    assert row["cut_reason"] == f"the file ends after its last whole record, at byte {at}"


def test_a_file_copied_while_the_session_runs_has_no_footer_and_loses_at_most_the_open_chunk(tmp_path: Path) -> None:
    events = long_events(300)
    live = tmp_path / "live.mcap"
    rec = Recorder(live, METADATA, START_NS)
    for event in events[:-1]:
        rec.write(event)
    snapshot = tmp_path / "killed.mcap"
    shutil.copyfile(live, snapshot)  # what SIGKILL would leave: the recorder writes through, unbuffered
    rec.write(events[-1])
    rec.close()
    frames = load_session(snapshot)
    row = frames["session"].iloc[0]
    assert row["cut"]
    assert row["truncated"]
    assert not row["footer"]
    assert not row["ended"]
    last = frames["harps/drone"].index.max()
    assert last == _chunk_end_t(live, snapshot.stat().st_size)
    spans = [(c.message_end_time - c.message_start_time) / 1e9 for c in summary_of(live).chunk_indexes]
    assert 300 - last <= max(spans) + 1.0  # within one chunk of the end
    assert row["seed"] == 7  # the metadata record comes before the first chunk


def test_a_damaged_chunk_ends_the_reading_there(tmp_path: Path) -> None:
    full = write_events(tmp_path / "full.mcap", long_events(300))
    chunks = summary_of(full).chunk_indexes
    third = chunks[2]
    data = bytearray(full.read_bytes())
    middle = third.chunk_start_offset + third.chunk_length // 2
    data[middle : middle + 64] = bytes(64)  # zeros inside the compressed bytes
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    frames = load_session(damaged)
    row = frames["session"].iloc[0]
    assert row["cut"]
    assert row["truncated"]
    assert "damaged record" in row["cut_reason"]
    assert frames["harps/drone"].index.max() == (chunks[1].message_end_time - START_NS) / 1e9


def test_a_file_cut_in_its_footer_has_every_message_and_is_not_cut(tmp_path: Path) -> None:
    full = write_trial(tmp_path / "t.mcap")
    data = full.read_bytes()
    short = tmp_path / "short.mcap"
    short.write_bytes(data[:-30])  # into the footer record: the data section is whole
    frames = load_session(short)
    row = frames["session"].iloc[0]
    assert not row["footer"]
    assert not row["truncated"]
    assert row["ended"]
    assert not row["cut"]
    assert len(frames["harps/drone"]) == 42


def test_a_finished_file_without_a_trial_end_is_cut(tmp_path: Path) -> None:
    frames = load_session(write_events(tmp_path / "noend.mcap", long_events(20)[:-1]))
    row = frames["session"].iloc[0]
    assert row["footer"]
    assert not row["truncated"]
    assert not row["ended"]
    assert row["cut"]
    assert "/harps/trial/end" in row["cut_reason"]
    assert frames["harps/truth"].attrs["cut"] is True


def test_a_file_cut_before_its_first_chunk_still_loads_empty_frames(tmp_path: Path) -> None:
    full = write_events(tmp_path / "full.mcap", long_events(50))
    tiny = tmp_path / "tiny.mcap"
    tiny.write_bytes(full.read_bytes()[:200])
    frames = load_session(tiny)
    assert set(frames) == TOPIC_KEYS
    assert frames["session"]["cut"].iloc[0]
    drone = frames["harps/drone"]
    assert len(drone) == 0
    assert drone.index.name == "t"
    assert drone["x"].dtype == np.float64


def test_a_camera_channel_appears_as_its_own_frame(tmp_path: Path) -> None:
    path = tmp_path / "camera.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="harps", library="test")
        schema = writer.register_schema(
            "harps.Camera",
            "jsonschema",
            json.dumps(
                {"type": "object", "properties": {"t": {"type": "number"}, "camera": {"type": "integer"}}}
            ).encode(),
        )
        channel = writer.register_channel("/harps/camera", "json", schema)
        writer.add_metadata("harps.session", {"scenario": "default", "seed": "1"})
        for t, name in ((2.0, 2), (5.5, 1)):
            writer.add_message(
                channel, START_NS + int(t * 1e9), json.dumps({"t": t, "camera": name}).encode(), START_NS
            )
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish is unannotated
    frames = load_session(path)
    camera = frames["harps/camera"]
    assert list(camera.index) == [2.0, 5.5]
    assert list(camera["camera"]) == [2, 1]
    assert frames["session"]["cut"].iloc[0]  # no trial end


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (None, "no such file"),
        (b"", "empty"),
        (b"time,x,y\n1,2,3\n", "not an MCAP file"),
        (b"\x89PNG\r\n\x1a\n" + bytes(100), "not an MCAP file"),
    ],
)
def test_what_is_not_a_session_log_says_so(tmp_path: Path, content: bytes | None, fragment: str) -> None:
    path = tmp_path / "broken.mcap"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SessionLogError) as exc:
        load_session(path)
    assert fragment in str(exc.value)
    assert str(path) in str(exc.value)
    assert isinstance(exc.value, HarpsError)  # what the front ends catch


def test_a_folder_and_a_foreign_mcap_file_are_refused(tmp_path: Path) -> None:
    with pytest.raises(SessionLogError, match="folder"):
        load_session(tmp_path)
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/camera/image", "json", 0)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish is unannotated
    with pytest.raises(SessionLogError, match="not a HARPS session log"):
        load_session(foreign)


def test_an_old_null_answer_reads_as_no_answer(tmp_path: Path) -> None:
    """Logs from before don't-know, timeout and unavailable were told apart say "null"."""
    events = [e if not isinstance(e, AnswerGiven) else dataclasses.replace(e, answer="null") for e in trial_events()]
    answers = load_session(write_events(tmp_path / "old.mcap", events))["harps/answer"]
    assert set(answers["answer"]) == {"no_answer"}
    assert isinstance(answers["answer"].dtype, pd.CategoricalDtype)
