"""Every Foxglove message a session writes is valid under Foxglove's own published JSON schemas
(kept in tests/data/foxglove), so the logs open in Foxglove Studio as its well-known types."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from tests.harps_tui.console_apps import sample_logs

SCHEMAS = Path(__file__).resolve().parents[1] / "data" / "foxglove"
TOPICS = {"/belief/grid": "Grid", "/drone/fix": "LocationFix", "/scene": "SceneUpdate", "/log": "Log"}


def published(name: str) -> dict:
    return json.loads((SCHEMAS / f"{name}.json").read_text())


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
    for path in logs:
        seen = dict.fromkeys(TOPICS, 0)
        with path.open("rb") as f:
            for schema, channel, message in make_reader(f).iter_messages(topics=list(TOPICS)):
                name = TOPICS[channel.topic]
                assert schema is not None and schema.name == f"foxglove.{name}", (path.name, channel.topic)
                payload = json.loads(message.data)
                reference = published(name)
                jsonschema.validate(payload, reference)
                missing = set(reference.get("required", reference["properties"])) - set(payload)
                assert not missing, (path.name, channel.topic, missing)
                seen[channel.topic] += 1
        assert all(seen.values()), (path.name, seen)


def test_the_grid_payload_decodes_as_its_fields_say(logs: list[Path]) -> None:
    with logs[0].open("rb") as f:
        _, _, message = next(iter(make_reader(f).iter_messages(topics=["/belief/grid"])))
    grid = json.loads(message.data)
    (field,) = grid["fields"]
    assert field["type"] == 7 and field["name"] == "probability"  # FLOAT32
    values = np.frombuffer(base64.b64decode(grid["data"]), dtype="<f4")
    assert len(values) * grid["cell_stride"] == len(base64.b64decode(grid["data"]))
    assert grid["row_stride"] == grid["column_count"] * grid["cell_stride"]
    assert values.sum() == pytest.approx(1.0, abs=1e-4)


def test_foxglove_stamps_are_on_the_logs_clock(logs: list[Path]) -> None:
    """Every Foxglove message's ``timestamp`` is its ``log_time`` (the wall-clock start plus the
    simulated time), so the Log panel shows the session's date and seeking stays in the recording."""
    for path in logs:
        with path.open("rb") as f:
            for _, channel, message in make_reader(f).iter_messages(topics=list(TOPICS)):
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
