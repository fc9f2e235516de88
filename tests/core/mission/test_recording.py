"""The session recorder: topics and schemas as documented, round trip, crash safety, the real sim log."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import typing
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from harps.core.errors import SettingError
from harps.core.mission.events import (
    ALL_EVENT_TYPES,
    AnswerGiven,
    BeliefGrid,
    BeliefSummary,
    CameraSwitched,
    CommandEntered,
    Decision,
    DroneState,
    Event,
    QuestionAsked,
    SketchAdded,
    SketchRetired,
    StatementMade,
    SurveyAnswered,
    TrialEnded,
    TrialStarted,
    Truth,
)
from harps.core.mission.recording import (
    FOXGLOVE_TOPICS,
    MAX_CHUNK_BYTES,
    METADATA_NAME,
    Recorder,
    event_schema,
)
from tests.support.paths import REPOSITORY

DOCS = REPOSITORY / "docs" / "topics.md"

SAMPLES = [
    TrialStarted(0.0, "both", "predictive", 7, "valley", "sim", 20, "pomcp"),
    DroneState(1.0, 10.0, 20.0, 90.0, 15.0, 3, 1, 599.0),
    Truth(1.0, 100.0, 200.0, "road", 0),
    BeliefSummary(1.0, 1.0, 2.0, 3.0, 0.5, 4.0, 2.6, 900.0, 900.0, 0.8, "second", 0, False, False),
    Decision(
        1.0,
        0,
        2,
        3,
        7,
        "Is the target North of Pond?",
        "search",
        100,
        0.01,
        3,
        12.5,
        ["fly to 3: 12.5 (40)"],
        [0, 7],
        1,
        100,
    ),
    QuestionAsked(1.0, 7, "Is the target North of Pond?", 0, 16.0),
    AnswerGiven(
        3.0,
        7,
        "Is the target North of Pond?",
        "yes",
        2.0,
        "north",
        "Pond",
        0.9,
        [0.0, 0.1, 0.9, 0.0, 0.1, 0.0],
        1.0,
        2.0,
    ),
    StatementMade(
        4.0,
        "Target is North of Pond",
        "north",
        "Pond",
        False,
        False,
        "sim",
        0.9,
        [0.0, 0.1, 0.9, 0.0, 0.1, 0.0],
        1.0,
        2.0,
        0.5,
    ),
    SketchAdded(
        5.0,
        "Pond",
        [0.0, 0.0, 10.0, 0.0, 5.0, 8.0],
        [0.0, 0.0, 10.0, 0.0, 5.0, 8.0],
        [0.0, 0.0, 10.0, 0.0, 5.0, 8.0],
        0.0,
        1,
        "sim",
    ),
    BeliefGrid(5.0, 2, 2, 500.0, [0.1, 0.2, 0.3, 0.4]),
    CommandEntered(5.0, "cam 3", True, "camera 3: Farm"),
    CameraSwitched(5.0, 3, "Farm"),
    SketchRetired(5.0, "Pond", 2),
    SurveyAnswered(6.0, "mdmt", "reliable", "Predictable", None),
    TrialEnded(6.0, "capture", True, 6.0, 1, 1, 1, 1, 1),
]


def record(path: Path, events: Sequence[Event], chunk_size: int = 4 * 1024, close: bool = True) -> Recorder:
    roads = (np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]), np.array([[0, 1], [1, 2]]))
    rec = Recorder(
        path,
        {"seed": 7, "scenario": "default", "config": {"mode": "both"}},
        1_700_000_000_000_000_000,
        roads=roads,
        chunk_size=chunk_size,
        console=True,
    )
    for e in events:
        rec.write(e)
    if close:
        rec.close()
    return rec


def documented_topics() -> dict[str, str]:
    """topic -> its row of the table in docs/topics.md."""
    rows = {}
    for line in DOCS.read_text().splitlines():
        m = re.match(r"\| `(/[^`]+)` \|", line)
        if m:
            rows[m.group(1)] = line
    return rows


def test_every_event_kind_has_a_sample() -> None:
    assert {type(e) for e in SAMPLES} == set(ALL_EVENT_TYPES)


def test_the_topic_table_documents_every_topic_and_field() -> None:
    rows = documented_topics()
    expected = {k.TOPIC for k in ALL_EVENT_TYPES} | set(FOXGLOVE_TOPICS)
    assert set(rows) == expected
    for kind in ALL_EVENT_TYPES:
        if kind is BeliefGrid:
            continue  # logged in Foxglove's Grid layout, documented as such
        row = rows[kind.TOPIC]
        assert f"`{kind.SCHEMA}`" in row
        for f in fields(kind):
            assert f"`{f.name}`" in row, f"{kind.TOPIC}: field {f.name} is not documented"


def test_round_trip_every_topic_and_payload(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    record(path, SAMPLES)
    with path.open("rb") as f:
        reader = make_reader(f)
        got = [(c.topic, s.name if s else "", json.loads(m.data), m.log_time) for s, c, m in reader.iter_messages()]
        meta = list(reader.iter_metadata())
        summary = reader.get_summary()
        assert summary is not None
    assert {t for t, *_ in got} == set(documented_topics())
    harps = [(t, d) for t, s, d, _ in got if s.startswith("harps.")]
    assert harps == [(e.TOPIC, json.loads(json.dumps(e.message()))) for e in SAMPLES if not isinstance(e, BeliefGrid)]
    grid = next(d for t, _, d, _ in got if t == "/belief/grid")
    values = np.frombuffer(__import__("base64").b64decode(grid["data"]), dtype="<f4")
    assert grid["column_count"] == 2
    assert grid["row_stride"] == 8
    assert values.tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4])
    stamps = {t: ts for t, _, d, ts in got if t == "/harps/answer"}
    assert stamps["/harps/answer"] == 1_700_000_000_000_000_000 + 3_000_000_000  # wall start + simulated time
    assert meta[0].name == METADATA_NAME
    assert json.loads(meta[0].metadata["config"]) == {"mode": "both"}
    assert meta[0].metadata["seed"] == "7"
    assert all(c.message_encoding == "json" for c in summary.channels.values())
    assert all(s.encoding == "jsonschema" for s in summary.schemas.values())


def test_messages_match_their_generated_schemas(tmp_path: Path) -> None:
    kinds = {
        "number": (int, float),
        "integer": (int,),
        "string": (str,),
        "boolean": (bool,),
        "array": (list,),
        "null": (type(None),),
    }
    for e in SAMPLES:
        if isinstance(e, BeliefGrid):
            continue
        schema = event_schema(type(e))
        message = json.loads(json.dumps(e.message()))
        assert set(message) == set(schema["properties"]) == set(schema["required"])
        for key, prop in schema["properties"].items():
            allowed = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
            assert isinstance(message[key], tuple(t for a in allowed for t in kinds[a])), (e.TOPIC, key)


def test_optional_fields_are_nullable_in_the_schema() -> None:
    props = event_schema(TrialEnded)["properties"]
    assert props["time_to_capture_s"]["type"] == ["number", "null"]
    assert props["captured"]["type"] == "boolean"
    assert event_schema(SketchAdded)["properties"]["points"] == {"type": "array", "items": {"type": "number"}}
    assert typing.get_type_hints(SketchAdded)["speed_factor"] == float | None


def test_chunks_stay_within_the_limit_and_a_cut_file_reads_up_to_the_cut(tmp_path: Path) -> None:
    with pytest.raises(SettingError, match="chunk_size"):
        Recorder(tmp_path / "big.mcap", {}, 0, chunk_size=MAX_CHUNK_BYTES + 1)
    events = [DroneState(float(t), float(t), 0.0, 90.0, 15.0, 1, 0, 600.0 - t) for t in range(1, 601)]
    path = tmp_path / "live.mcap"
    rec = record(path, events, chunk_size=4 * 1024, close=False)  # as if the process was killed now
    cut = tmp_path / "cut.mcap"
    shutil.copy(path, cut)
    rec.close()
    with pytest.raises(McapError), cut.open("rb") as f:
        list(make_reader(f).iter_messages())  # the seeking reader needs the summary a cut file lacks
    times = []
    with cut.open("rb") as f:
        try:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Message):
                    payload = json.loads(r.data)
                    if "t" in payload:
                        times.append(payload["t"])
        except Exception:
            pass
    assert times
    assert max(times) >= 600 - 25
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.statistics is not None
    assert summary.statistics.chunk_count > 10
    assert all(ci.chunk_length <= MAX_CHUNK_BYTES for ci in summary.chunk_indexes)


def test_a_logs_metadata_says_how_the_robot_reads_the_operator() -> None:
    """The assumed accuracy and availability and the reading of a statement's landmark are the
    scenario's, not the session's: the metadata carries them, so two logs read differently say so."""
    from harps.core.domain.scenario import load_scenario
    from harps.core.mission.session import SessionConfig
    from harps.core.mission.trial import TrialSpec, session_metadata

    scenario = load_scenario("default")
    off = dataclasses.replace(scenario, human=dataclasses.replace(scenario.human, reference_any=1.0))
    config = session_metadata(TrialSpec(seed=1, session=SessionConfig()), off)["config"]
    assert (config["assumed_accuracy"], config["reference_scale_m"], config["reference_any"]) == (0.9, 50.0, 1.0)
