"""Every Foxglove message a session writes is valid under Foxglove's own published JSON schemas
(kept in core/mission/foxglove_schemas, and embedded whole in every log), so the logs open in
Foxglove Studio as its well-known types."""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader  # the official reader; every call checks the CRCs

from tests.support.console_apps import sample_logs
from tests.support.paths import REPOSITORY

SCHEMAS = REPOSITORY / "core" / "mission" / "foxglove_schemas"
TOPICS = {
    "/belief/grid": "Grid",
    "/drone/fix": "LocationFix",
    "/scene/map": "SceneUpdate",
    "/scene/drone": "SceneUpdate",
    "/scene/target": "SceneUpdate",
    "/log": "Log",
}


def published(name: str) -> dict[str, Any]:
    schema: dict[str, Any] = json.loads((SCHEMAS / f"{name}.json").read_text())
    return schema


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    # A label with markup characters: the scene's text primitive must carry it as typed.
    return list(sample_logs(tmp_path_factory.mktemp("foxglove"), label="[b]Pond", console_seconds=30))


def test_the_kept_schemas_are_foxglove_schemas() -> None:
    for name in TOPICS.values():
        schema = published(name)
        assert schema["title"] == f"foxglove.{name}"
        jsonschema.validators.validator_for(schema).check_schema(schema)


def test_every_foxglove_message_validates_against_the_published_schema(logs: list[Path]) -> None:
    # One checked validator per schema: jsonschema.validate would re-check the schema for every message.
    validators: dict[str, tuple[dict[str, Any], Any]] = {}
    for name in set(TOPICS.values()):
        reference = published(name)
        cls = jsonschema.validators.validator_for(reference)
        cls.check_schema(reference)
        validators[name] = (reference, cls(reference))
    for path in logs:
        seen = dict.fromkeys(TOPICS, 0)
        with path.open("rb") as f:
            for schema, channel, message in make_reader(f, validate_crcs=True).iter_messages(topics=list(TOPICS)):
                name = TOPICS[channel.topic]
                assert schema is not None, (path.name, channel.topic)
                assert schema.name == f"foxglove.{name}", (path.name, channel.topic)
                payload = json.loads(message.data)
                reference, validator = validators[name]
                validator.validate(payload)
                missing = set(reference.get("required", reference["properties"])) - set(payload)
                assert not missing, (path.name, channel.topic, missing)
                seen[channel.topic] += 1
        assert all(seen.values()), (path.name, seen)


def test_the_grid_payload_decodes_as_its_fields_say(logs: list[Path]) -> None:
    with logs[0].open("rb") as f:
        _, _, message = next(iter(make_reader(f, validate_crcs=True).iter_messages(topics=["/belief/grid"])))
    grid = json.loads(message.data)
    (field,) = grid["fields"]
    assert field["type"] == 7
    assert field["name"] == "probability"
    values = np.frombuffer(base64.b64decode(grid["data"]), dtype="<f4")
    assert len(values) * grid["cell_stride"] == len(base64.b64decode(grid["data"]))
    assert grid["row_stride"] == grid["column_count"] * grid["cell_stride"]
    assert values.sum() == pytest.approx(1.0, abs=1e-4)


def test_foxglove_stamps_are_on_the_logs_clock(logs: list[Path]) -> None:
    """Every Foxglove message's ``timestamp`` is its ``log_time`` (the wall-clock start plus the
    simulated time), so the Log panel shows the session's date and seeking stays in the recording."""
    for path in logs:
        with path.open("rb") as f:
            for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(topics=list(TOPICS)):
                payload = json.loads(message.data)
                stamps = [payload["timestamp"]] if "timestamp" in payload else []
                stamps += [e["timestamp"] for e in payload.get("entities", [])]
                assert stamps, channel.topic
                for stamp in stamps:
                    assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == message.log_time, channel.topic


@pytest.mark.parametrize(
    ("t", "sec", "nsec"), [(4.9999999997, 5, 0), (0.0, 0, 0), (1.5, 1, 500_000_000), (2.0000000004, 2, 0)]
)
def test_a_stamp_is_rounded_to_the_nearest_nanosecond(t: float, sec: int, nsec: int) -> None:
    from harps.core.mission.recording import foxglove_time, log_clock_ns

    start = 1_700_000_000_000_000_000
    assert foxglove_time(log_clock_ns(start, t)) == {"sec": 1_700_000_000 + sec, "nsec": nsec}


def test_every_scene_message_is_whole_on_its_own(logs: list[Path]) -> None:
    """A player that seeks shows the latest message per topic: the latest map message must hold
    every road and every sketch so far, and the drone and the target topics their entity."""
    for path in logs:
        sketches: set[str] = set()
        maps = 0
        with path.open("rb") as f:
            for _, channel, message in make_reader(f, validate_crcs=True).iter_messages():
                payload = json.loads(message.data)
                if channel.topic == "/harps/sketch":
                    sketches.add(f"sketch-{payload['label']}")
                elif channel.topic == "/scene/map":
                    ids = {e["id"] for e in payload["entities"]}
                    (roads,) = (e for e in payload["entities"] if e["id"] == "roads")
                    assert len(roads["lines"][0]["points"]) > 80, (path.name, sketches - ids)
                    assert sketches <= ids, (path.name, sketches - ids)
                    maps += 1
                elif channel.topic in ("/scene/drone", "/scene/target"):
                    (entity,) = payload["entities"]
                    assert entity["id"] == channel.topic.rsplit("/", 1)[1]
        assert maps == 1 + len(sketches), path.name  # the start, then each sketch
        assert sketches, path.name


def test_the_drone_points_along_its_heading_with_its_cone() -> None:
    from harps.core.mission.events import DroneState
    from harps.core.mission.recording import drone_scene

    east = drone_scene(0, DroneState(1.0, 100.0, 200.0, 90.0, 15.0, 1, 0, 599.0), (30.0, 150.0))
    (entity,) = east["entities"]
    (arrow,) = entity["arrows"]
    q = arrow["pose"]["orientation"]
    assert arrow["pose"]["position"] == {"x": 100.0, "y": 200.0, "z": 0.0}
    assert abs(q["z"]) < 1e-12
    assert abs(q["w"] - 1.0) < 1e-12
    (cone,) = entity["triangles"]
    far = [p for p in cone["points"] if p["x"] > 0]
    assert len(far) == 2
    assert all(abs(math.hypot(p["x"], p["y"]) - 150.0) < 1e-3 for p in far)
    north = drone_scene(0, DroneState(1.0, 0.0, 0.0, 0.0, 15.0, 1, 0, 599.0), None)["entities"][0]
    qn = north["arrows"][0]["pose"]["orientation"]
    assert abs(qn["z"] - math.sin(math.pi / 4)) < 1e-6
    assert north["triangles"] == []


def test_the_shipped_layout_shows_topics_the_logs_have(logs: list[Path]) -> None:
    """docs/foxglove-layout.json: every panel in its tree is configured, and every topic it names
    is in a log (so importing it shows data, not empty panels)."""
    layout = json.loads((REPOSITORY / "docs" / "foxglove-layout.json").read_text())

    def panels(node: object) -> list[str]:
        return [node] if isinstance(node, str) else [p for k in ("first", "second") for p in panels(node[k])]  # type: ignore[index]

    ids = panels(layout["layout"])
    assert sorted(ids) == sorted(layout["configById"])
    assert len(ids) == 5
    with logs[0].open("rb") as f:
        topics = {c.topic for c in make_reader(f, validate_crcs=True).get_summary().channels.values()}  # type: ignore[union-attr]
    named = set(layout["configById"]["3D!harpsscene"]["topics"])
    named |= {p["value"].split(".")[0] for p in layout["configById"]["Plot!harpsspread"]["paths"]}
    named |= {
        layout["configById"][k][key]
        for k, key in (
            ("Map!harpsmap", "followTopic"),
            ("Log!harpslog", "topicToRender"),
            ("RawMessages!harpsraw", "topicPath"),
        )
    }
    assert named <= topics, named - topics


def test_every_log_embeds_the_published_schemas_whole(logs: list[Path]) -> None:
    with logs[0].open("rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    assert summary is not None
    embedded = {s.name: json.loads(s.data) for s in summary.schemas.values() if s.name.startswith("foxglove.")}
    assert set(embedded) == {f"foxglove.{name}" for name in set(TOPICS.values())}
    for name, schema in embedded.items():
        assert schema == published(name.removeprefix("foxglove.")), name  # descriptions and required included
