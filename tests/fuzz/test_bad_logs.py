"""Foreign, ill-typed and bit-flipped MCAP files: refused in one line with exit 2 when they are not
HARPS's, and reported as damaged, never as complete, when a bit of a HARPS log was changed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.writer import Writer

from harps.analysis.session_log import ForeignLogError, SessionLogError, load_session
from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.core.mission.events import BeliefSummary
from harps.core.mission.recording import event_schema
from tests.support.fuzz_budget import examples
from tests.support.mcap_summary import summary_of
from tests.support.outcomes import returned_or_raised
from tests.support.session_logs import START_NS, write_trial

GOOD_BELIEF = {
    "t": 1.0, "mean_x": 1.0, "mean_y": 2.0, "cov_xx": 1.0, "cov_xy": 0.0, "cov_yy": 1.0, "spread_m": 1.4,
    "ess": 900.0, "ess_before": 900.0, "p_road": 0.5, "update": "second", "reinvigorated": 0, "discarded": False,
    "collapsed": False,
}  # fmt: skip


def _foreign(
    path: Path,
    payload: Any,
    *,
    schema_name: str = BeliefSummary.SCHEMA,
    encoding: str = "jsonschema",
    metadata: dict[str, str] | None = None,
) -> Path:
    """An MCAP file another program might write: one /harps/belief channel and one message."""
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="other", library="someone else")
        schema = writer.register_schema(schema_name, encoding, json.dumps(event_schema(BeliefSummary)).encode())
        channel = writer.register_channel(BeliefSummary.TOPIC, "json", schema)
        writer.add_metadata("harps.session", metadata or {"scenario": "default", "seed": "1"})
        data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
        writer.add_message(channel, START_NS, data, START_NS)
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish is unannotated
    return path


FOREIGN = [
    ("a number where a number belongs is fine, a string is not", {**GOOD_BELIEF, "ess": "900"}, {}, "field 'ess'"),
    ("a flag as a number", {**GOOD_BELIEF, "discarded": 0}, {}, "field 'discarded'"),
    ("an integer as a float", {**GOOD_BELIEF, "reinvigorated": 1.5}, {}, "field 'reinvigorated'"),
    ("no time", {k: v for k, v in GOOD_BELIEF.items() if k != "t"}, {}, "no time"),
    ("the time as text", {**GOOD_BELIEF, "t": "1.0"}, {}, "no time"),
    ("another program's schema name", GOOD_BELIEF, {"schema_name": "ros.Belief"}, "has schema 'ros.Belief'"),
    ("another encoding", GOOD_BELIEF, {"encoding": "protobuf"}, "(protobuf"),
    ("a seed that is not a number", GOOD_BELIEF, {"metadata": {"seed": "abc"}}, "'seed'"),
    ("a config that is not an object", GOOD_BELIEF, {"metadata": {"config": "[1, 2]"}}, "'config'"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "payload", "options", "words"), FOREIGN, ids=[f[0] for f in FOREIGN])
def test_a_foreign_or_ill_typed_log_is_refused_in_one_line(
    tmp_path: Path, capsys, case: str, payload: Any, options: dict[str, Any], words: str
) -> None:
    path = _foreign(tmp_path / "foreign.mcap", payload, **options)
    with pytest.raises(ForeignLogError, match="not a session log HARPS wrote") as caught:
        load_session(path)
    assert str(caught.value).startswith(str(path))
    assert words in str(caught.value)
    assert main(["analyze", str(path)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert words in err
    assert "Traceback" not in err


@pytest.mark.parametrize("payload", [b"[1, 2]", b"3", b'"text"', b"null"])
def test_a_message_that_is_json_but_not_an_object_is_left_out_and_the_file_marked_damaged(
    tmp_path: Path, payload: bytes
) -> None:
    frames = load_session(_foreign(tmp_path / "odd.mcap", payload))
    row = frames["session"].iloc[0]
    assert row["damaged"]
    assert row["cut"]
    assert row["skipped_messages"] == 1
    assert len(frames["harps/belief"]) == 0


def test_an_old_log_without_the_newer_fields_still_loads_with_empty_columns(tmp_path: Path) -> None:
    old = {k: v for k, v in GOOD_BELIEF.items() if k not in ("ess_before", "collapsed")}
    belief = load_session(_foreign(tmp_path / "old.mcap", old))["harps/belief"]
    assert "ess_before" in belief
    assert belief["ess_before"].isna().all()
    assert "collapsed" in belief


def test_replay_refuses_a_foreign_log_in_one_line(tmp_path: Path) -> None:
    path = _foreign(tmp_path / "foreign.mcap", {**GOOD_BELIEF, "ess": "900"})
    proc = subprocess.run(
        [sys.executable, "-m", "harps", "replay", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == EXIT_USAGE
    assert proc.stderr.count("\n") == 1
    assert "field 'ess'" in proc.stderr
    assert "Traceback" not in proc.stderr


def _flip(data: bytes, rng: np.random.Generator, bits: int) -> bytes:
    out = bytearray(data)
    for _ in range(bits):
        i = int(rng.integers(len(out)))
        out[i] ^= 1 << int(rng.integers(8))
    return bytes(out)


def test_bit_flipped_logs_are_refused_or_reported_damaged_never_read_as_complete(tmp_path: Path) -> None:
    original = write_trial(tmp_path / "trial.mcap")
    data = original.read_bytes()
    reference = load_session(original)
    messages = int(reference["session"]["messages"].iloc[0])
    rng = np.random.default_rng(5)
    outcomes = {"refused": 0, "damaged or cut": 0, "unchanged": 0}
    flipped = tmp_path / "flipped.mcap"
    for _ in range(examples(40)):
        flipped.write_bytes(_flip(data, rng, int(rng.integers(1, 4))))
        frames = returned_or_raised(SessionLogError, load_session, flipped)
        if isinstance(frames, SessionLogError):
            assert "\n" not in str(frames)
            outcomes["refused"] += 1
            continue
        row = frames["session"].iloc[0]
        if row["damaged"] or row["cut"]:
            assert row["cut"]
            assert row["cut_reason"]
            outcomes["damaged or cut"] += 1
            continue
        # read as complete: then every message is there and reads as before (the flip hit padding,
        # an index the reader does not need, or an unused byte of a string's record)
        assert int(row["messages"]) == messages
        for key in ("harps/drone", "harps/belief", "harps/decision", "harps/trial/end"):
            assert frames[key].drop(columns="session").equals(reference[key].drop(columns="session")), key
        outcomes["unchanged"] += 1
    assert outcomes["damaged or cut"] > 0


def test_analyze_reports_a_damaged_log_as_damaged(tmp_path: Path, capsys) -> None:
    """A bit flipped in the middle of a chunk: a column, a warning line and the JSON field say so."""
    original = write_trial(tmp_path / "trial.mcap")
    chunk = summary_of(original).chunk_indexes[0]
    data = bytearray(original.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x10
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    main(["analyze", str(damaged), "--json"])
    captured = capsys.readouterr()
    row = json.loads(captured.out)["trials"][0]
    assert row["damaged"] is True
    assert row["cut"] is True
    assert "damaged" in captured.err
    assert str(damaged) in captured.err
