"""Session logs (MCAP) to pandas: one tidy frame per topic, cut files read up to the cut.

Key scheme of :func:`load_session`'s result (every key always present for a HARPS log):

- ``"harps/<name>"`` for every ``/harps/<name>`` topic (the topic without its leading slash):
  ``"harps/trial/start"``, ``"harps/trial/end"``, ``"harps/drone"``, ``"harps/truth"``,
  ``"harps/belief"``, ``"harps/decision"``, ``"harps/question"``, ``"harps/answer"``,
  ``"harps/statement"``, ``"harps/sketch"``, and any other ``harps/*`` topic
  (the console's ``"harps/camera"``, ``"harps/command"`` and ``"harps/survey"`` appear only when
  the file has that channel, which is how the metrics tell "no camera topic" from "no camera
  switches"). Columns are the event's fields
  (:mod:`harps.core.mission.events`) except ``t``; list fields stay Python lists in object columns; numbers,
  integers and flags get float64 / int64 / bool from the channel's JSON schema (so a float field
  written as ``3`` is still float, and ``time_to_capture_s`` null is NaN).
  Closed sets are categoricals: ``harps/answer``'s ``answer`` (:data:`ANSWER_OUTCOMES`; an old
  log's "null" reads as ``no_answer``), the ``relation`` of answers and statements, and
  ``harps/belief``'s ``update``. Answers' and statements' ``label_probabilities`` become the
  named columns ``p_inside`` ... ``p_west`` (NaN for the mode question).
- ``"harps/decision/top_actions"``: each decision's ranked actions, one row each: ``decision``
  (its index), ``rank`` (1 = best), ``action``, ``value``, ``visits``.
- ``"belief/grid"``: the ``foxglove.Grid`` heatmap decoded: ``columns``, ``rows``, ``cell_m``
  and ``probabilities``, one (rows, columns) float32 numpy array per row, row 0 the south edge.
- ``"log"``: the ``foxglove.Log`` lines flat: ``level``, ``message``, ``name``.
- ``"session"``: one row (a plain RangeIndex, not ``t``): ``file``, ``session``, ``cut``,
  ``truncated``, ``damaged`` (a record failed its CRC check or a message could not be decoded),
  ``ended``, ``footer``, ``cut_reason`` ("" for a complete file, else why it is cut),
  ``messages`` (every message read, decoded or not), ``skipped_messages`` (undecodable),
  ``last_t`` (the latest ``t`` of any ``harps/*`` frame), ``topics`` (every channel in the file)
  and every field of the ``harps.session`` metadata record (``seed`` and ``start_ns`` as ints,
  ``config`` and ``versions`` as dicts parsed from their JSON, the rest the strings the recorder
  wrote; None for a field the file lacks).

``/drone/fix`` and the ``/scene/*`` topics are read past without JSON decoding: they only repeat
``/harps/drone`` (as latitude and longitude and as a 3D arrow), ``/harps/truth``, the
scenario's roads and ``/harps/sketch`` for Foxglove's benefit.

Every topic frame is indexed by the simulated time ``t`` (float seconds, index name ``"t"``),
in file order, and has a ``session`` column (the file's stem) and a ``log_time`` column: UTC
datetimes on the log's clock (the session's wall-clock start plus ``t``; NaT without the
metadata), so ``frame.resample("10s", on="log_time")`` works. ``frame.attrs`` holds
``session`` and ``cut`` too.

A file is *cut* when it is *truncated* (the data section does not end: SIGKILL, a full disk, a
copy made while the session ran, or a damaged record; everything before the first unreadable
record is kept), when it is *damaged* (every chunk and the data section carry CRCs, and they are
checked; a message that is not JSON is left out) or when it did not *end* (no
``/harps/trial/end`` message, even with a footer).

Files are validated against the schemas HARPS writes (:func:`~harps.core.mission.recording.event_schema`):
a ``/harps/*`` channel of a HARPS event must carry its schema, and each of its messages must be
a JSON object with a numeric ``t`` whose fields have the schema's types (fields may be missing:
older logs lack the newer ones, and their columns are then empty). Anything else raises
:class:`ForeignLogError`, one line naming the file, topic, message and field.
A file whose summary or footer alone is missing (killed while closing) has every message and is
not truncated; ``footer`` says whether the footer was read.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import re
import struct
import typing
from collections.abc import Callable, Iterator
from dataclasses import fields
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pandas as pd
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import CRCValidationError, StreamReader

from harps.core.domain.codebook import RELATION_NAMES
from harps.core.domain.softmax import RELATIONS
from harps.core.errors import HarpsError
from harps.core.mission.asking import OUTCOMES
from harps.core.mission.events import (
    ALL_EVENT_TYPES,
    BELIEF_UPDATES,
    EVENT_TYPES,
    AnswerGiven,
    BeliefGrid,
    BeliefSummary,
    Decision,
    Event,
    StatementMade,
    TrialEnded,
)
from harps.core.mission.recording import METADATA_NAME, event_schema

MCAP_MAGIC = b"\x89MCAP0\r\n"
HARPS_PREFIX = "/harps/"
GRID_TOPIC = BeliefGrid.TOPIC
LOG_TOPIC = "/log"
SESSION_KEY = "session"

_JSON_DTYPES = {"number": "float64", "integer": "int64", "boolean": "bool", "string": "str"}
"""pandas dtypes of JSON-schema types; "str" (pandas' string dtype) is only used for empty frames,
since pandas infers it for read strings anyway; arrays stay object columns of lists."""
_JSON_INT_FIELDS = ("seed", "start_ns")
_JSON_DICT_FIELDS = ("config", "versions")

try:  # the compression the writer uses; a damaged chunk raises its error
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover - zstandard is a dependency of mcap's writer here
    _ZstdError = McapError  # type: ignore[assignment,misc]

_READ_ERRORS: tuple[type[BaseException], ...] = (
    McapError,
    struct.error,
    EOFError,
    _ZstdError,
    UnicodeDecodeError,
    ValueError,
    OverflowError,
    MemoryError,
)
"""What reading past a cut (or into a damaged record) raises: end of file inside a record, a
short length field, a short compressed chunk, a garbled string or length, a damaged size field
too large to allocate (a chunk's uncompressed size)."""


class SessionLogError(HarpsError):
    """A file that cannot be read as a session log; the message names it and says what to do."""


def frame_key(topic: str) -> str:
    """The key of a topic's frame in :func:`load_session`'s result: the topic without its leading slash."""
    return topic.lstrip("/")


def _open_checked(path: Path) -> BinaryIO:
    """The file opened for reading past its magic, or :class:`SessionLogError` saying what is wrong."""
    if not path.exists():
        raise SessionLogError(f"{path}: no such file; give the path of a session log (.mcap) that harps wrote")
    if path.is_dir():
        raise SessionLogError(
            f"{path}: is a folder, not a session log; give a .mcap file (harps analyze takes folders)"
        )
    try:
        handle = open(path, "rb")  # noqa: SIM115 - closed by the caller
    except OSError as exc:
        raise SessionLogError(f"{path}: cannot be read ({exc.strerror}); check its permissions") from exc
    magic = handle.read(len(MCAP_MAGIC))
    if magic != MCAP_MAGIC:
        handle.close()
        if not magic:
            raise SessionLogError(
                f"{path}: the file is empty; the session wrote nothing to it, so there is nothing to analyse"
            )
        raise SessionLogError(
            f"{path}: not an MCAP file (it does not start with the MCAP magic bytes); "
            "give a .mcap session log that harps wrote"
        )
    return handle


class _Scan:
    """What one sequential pass over a file found: channels, schemas, metadata, payloads per topic."""

    def __init__(self) -> None:
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, str] | None = None
        self.rows: dict[str, list[dict[str, Any]]] = {}
        self.footer = False
        self.data_end = False
        self.error: str = ""
        self.damaged = False
        """A record failed its CRC or could not be decoded: something the recorder wrote was changed."""
        self.messages = 0
        self.skipped = 0
        self.start_ns: int | None = None
        """The session's wall-clock start (the metadata's ``start_ns``): the log clock's zero."""
        self.stated_messages: int | None = None
        """The message count of the summary's statistics record, when the file has one."""


class _Bounded:
    """A file whose reads never ask for more than it holds: a damaged length field inside a
    record (a chunk's data length of 35 TB) then ends in a short read, read as damage, instead
    of making the reader allocate the length it read."""

    def __init__(self, handle: BinaryIO) -> None:
        self._handle = handle
        self._size = os.fstat(handle.fileno()).st_size
        self._read = handle.read

    def read(self, size: int = -1) -> bytes:
        """At most ``size`` bytes, and never more than are left."""
        if 0 <= size <= 65536:  # every field and most records: nothing to bound
            return self._read(size)
        left = max(0, self._size - self._handle.tell())
        return self._read(left if size < 0 else min(size, left))

    def tell(self) -> int:
        """The position in the file."""
        return self._handle.tell()


def _records(handle: BinaryIO) -> Iterator[Any]:
    # From the start, so the reader checks the data section's CRC at its end as well as every
    # chunk's: a bit flipped inside a chunk fails it instead of reading as a complete file.
    handle.seek(0)
    return StreamReader(_Bounded(handle), validate_crcs=True, record_size_limit=1 << 30).records  # type: ignore[arg-type]


_Decoders = dict[int, tuple[str, Callable[[Message], dict[str, Any]]]]
"""Channel id -> (topic, decoder), for the channels whose messages are read."""


def _scan(handle: BinaryIO) -> _Scan:
    """Read every record up to the footer or the first one that cannot be read."""
    scan = _Scan()
    decoders: _Decoders = {}
    records = _records(handle)
    read_to = len(MCAP_MAGIC)  # where the last whole record ends (the reader takes the magic first)
    while True:
        try:
            record = next(records)
        except StopIteration:
            break
        except _READ_ERRORS as exc:
            # The generator is finished after raising: everything read up to here is kept.
            _note_read_error(scan, exc, handle.tell(), read_to)
            break
        read_to = handle.tell()
        if isinstance(record, Message):
            _take_message(scan, record, decoders)
        else:
            _take_record(scan, record, decoders)
    if scan.stated_messages is not None and scan.stated_messages != scan.messages and not scan.error:
        # A damaged record length makes the reader step over whole records; the CRCs still match
        # (the bytes stepped over are read), but the count the writer stated does not.
        scan.damaged = True
        scan.error = f"damaged: the file states {scan.stated_messages} messages, {scan.messages} could be read"
    return scan


def _note_read_error(scan: _Scan, exc: BaseException, where: int, read_to: int) -> None:
    """Why reading stopped at byte ``where`` (the last whole record ending at ``read_to``): a cut
    file, or damage."""
    if isinstance(exc, (EndOfFile, struct.error)):
        scan.error = (
            f"the file ends after its last whole record, at byte {where}"
            if where == read_to
            else f"the file ends inside a record at byte {where}"
        )
    elif isinstance(exc, CRCValidationError):
        scan.damaged = True
        scan.error = f"damaged: a record before byte {where} fails its CRC check; nothing after it is read"
    else:
        scan.damaged = True
        scan.error = f"damaged record before byte {where} ({type(exc).__name__}: {exc})"


def _take_message(scan: _Scan, record: Message, decoders: _Decoders) -> None:
    """A message: counted, and decoded into its topic's rows when its channel is one that is read."""
    scan.messages += 1
    entry = decoders.get(record.channel_id)
    if entry is None:
        return
    topic, decode = entry
    try:
        payload = decode(record)
    except (ValueError, TypeError, KeyError):  # one garbled message must not lose the trial
        scan.skipped += 1
        scan.damaged = True
        return
    check = _CHECKS.get(topic)
    if check is not None:
        check(payload, len(scan.rows[topic]))
    elif scan.start_ns is not None:  # a Foxglove message: its stamp is on the log's clock
        payload["t"] = (record.log_time - scan.start_ns) / 1e9
    scan.rows[topic].append(payload)


def _take_record(scan: _Scan, record: Any, decoders: _Decoders) -> None:
    """A record other than a message: a channel (and its decoder), schema, metadata or end mark."""
    if isinstance(record, Channel):
        _check_channel(record, scan.schemas.get(record.schema_id))
        scan.channels[record.id] = record
        decoder = _decoder(record.topic)
        if decoder is not None:
            decoders[record.id] = (record.topic, decoder)
            scan.rows.setdefault(record.topic, [])
    elif isinstance(record, Schema):
        scan.schemas[record.id] = record
    elif isinstance(record, Metadata) and record.name == METADATA_NAME:
        scan.metadata = dict(record.metadata)
        with contextlib.suppress(ValueError):
            scan.start_ns = int(scan.metadata.get("start_ns", ""))
    elif isinstance(record, DataEnd):
        scan.data_end = True
    elif isinstance(record, Statistics):
        scan.stated_messages = record.message_count
    elif isinstance(record, Footer):
        scan.footer = True


class ForeignLogError(SessionLogError):
    """An MCAP file whose ``/harps/*`` channels or messages do not fit the schemas HARPS writes."""


_KNOWN_EVENTS = {kind.TOPIC: kind for kind in ALL_EVENT_TYPES if kind.TOPIC != GRID_TOPIC}
_JSON_TYPES: dict[str, tuple[type, ...]] = {
    "number": (int, float),
    "integer": (int,),
    "boolean": (bool,),
    "string": (str,),
    "array": (list,),
    "null": (type(None),),
}
"""The Python types ``json.loads`` gives for each JSON-schema type, compared exactly (``type(v) in``):
``True`` is a bool, not a number, and 1.5 is not an integer."""


def _accepted(prop: dict[str, Any]) -> tuple[tuple[type, ...], tuple[type, ...] | None]:
    """The types a property accepts, and those of its items when it is an array."""
    kinds = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
    items = prop.get("items")
    return tuple(t for k in kinds for t in _JSON_TYPES[k]), None if items is None else _accepted(items)[0]


def _payload_check(kind: type[Event]) -> Callable[[dict[str, Any], int], None]:
    """A check of one decoded message against the JSON schema HARPS writes for ``kind``.

    ``t`` is required; other fields may be missing (a log from an older version lacks the fields
    added since), but a field that is there must have the schema's type. Built once per event
    class: it runs on every message of a log.
    """
    props = event_schema(kind)["properties"]
    fields_ = [(name, *_accepted(prop), prop["type"]) for name, prop in props.items()]

    def check(payload: dict[str, Any], index: int) -> None:
        if type(payload.get("t")) not in (int, float):
            raise ForeignLogError(f"{kind.TOPIC} message {index} has no time 't' of type number")
        for name, accepted, items, declared in fields_:
            if name not in payload:
                continue
            value = payload[name]
            if type(value) not in accepted or (
                items is not None and type(value) is list and any(type(v) not in items for v in value)
            ):
                expected = declared if isinstance(declared, str) else " or ".join(declared)
                got = type(value).__name__
                raise ForeignLogError(f"{kind.TOPIC} message {index}: field {name!r} is {got}, expected {expected}")

    return check


_CHECKS = {topic: _payload_check(kind) for topic, kind in _KNOWN_EVENTS.items()}


def _check_channel(channel: Channel, schema: Schema | None) -> None:
    """A ``/harps/*`` channel HARPS writes must carry HARPS's JSON schema for it."""
    kind = _KNOWN_EVENTS.get(channel.topic)
    if kind is None:
        return
    name = None if schema is None else schema.name
    encoding = None if schema is None else schema.encoding
    if channel.message_encoding != "json" or name != kind.SCHEMA or encoding != "jsonschema":
        raise ForeignLogError(
            f"channel {channel.topic} has schema {name!r} ({encoding}, messages {channel.message_encoding}),"
            f" not {kind.SCHEMA!r} (jsonschema, json)"
        )


def _harps_payload(message: Message) -> dict[str, Any]:
    payload = json.loads(message.data)
    if not isinstance(payload, dict):
        raise TypeError("a harps message must be a JSON object")
    return payload


def _stamp(payload: dict[str, Any]) -> float:
    stamp = payload["timestamp"]
    seconds: float = stamp["sec"] + stamp["nsec"] * 1e-9  # JSON numbers
    return seconds


def _grid_payload(message: Message) -> dict[str, Any]:
    """A ``foxglove.Grid`` as our BeliefGrid fields, the probabilities as a (rows, columns) array."""
    grid = json.loads(message.data)
    columns = int(grid["column_count"])
    values = np.frombuffer(base64.b64decode(grid["data"]), dtype="<f4")
    rows = len(values) // columns if columns else 0
    return {
        "t": _stamp(grid),
        "columns": columns,
        "rows": rows,
        "cell_m": float(grid["cell_size"]["x"]),
        "probabilities": values[: rows * columns].reshape(rows, columns),
    }


def _log_payload(message: Message) -> dict[str, Any]:
    line = json.loads(message.data)
    return {"t": _stamp(line), "level": line["level"], "message": line["message"], "name": line["name"]}


def _decoder(topic: str) -> Callable[[Message], dict[str, Any]] | None:
    """How to turn a topic's messages into rows; None for topics not decoded."""
    if topic.startswith(HARPS_PREFIX):
        return _harps_payload
    if topic == GRID_TOPIC:
        return _grid_payload
    if topic == LOG_TOPIC:
        return _log_payload
    return None


def _json_dtype(prop: dict[str, Any]) -> str | None:
    """The pandas dtype of a JSON-schema property (float for a nullable number), None to leave it."""
    kind = prop.get("type")
    if isinstance(kind, list):
        kinds = [k for k in kind if k != "null"]
        return "float64" if kinds in (["number"], ["integer"]) else None
    return _JSON_DTYPES.get(kind) if isinstance(kind, str) else None


def _event_dtypes(kind: type) -> dict[str, str | None]:
    """Column dtypes of an event class (for topics whose channel a cut file never reached)."""
    simple: dict[Any, str] = {float: "float64", int: "int64", bool: "bool", str: "str", float | None: "float64"}
    hints = typing.get_type_hints(kind)
    return {f.name: simple.get(hints[f.name]) for f in fields(kind) if f.name != "t"}


_GRID_DTYPES: dict[str, str | None] = {"columns": "int64", "rows": "int64", "cell_m": "float64", "probabilities": None}
_LOG_DTYPES: dict[str, str | None] = {"level": "int64", "message": "str", "name": "str"}
_EVENT_DTYPES: dict[str, dict[str, str | None]] = {
    kind.TOPIC: _event_dtypes(kind) for kind in ALL_EVENT_TYPES if kind.TOPIC != GRID_TOPIC
}


def _channel_dtypes(scan: _Scan, topic: str) -> dict[str, str | None]:
    """Column dtypes of a topic: from harps.core.mission.events for HARPS's own topics, else from the
    channel's JSON schema in the file."""
    if topic == GRID_TOPIC:
        return _GRID_DTYPES
    if topic == LOG_TOPIC:
        return _LOG_DTYPES
    if topic in _EVENT_DTYPES:
        return _EVENT_DTYPES[topic]
    for channel in scan.channels.values():
        schema = scan.schemas.get(channel.schema_id)
        if channel.topic == topic and schema is not None and schema.encoding == "jsonschema":
            try:
                props = json.loads(schema.data).get("properties", {})
            except ValueError:
                break
            return {name: _json_dtype(prop) for name, prop in props.items() if name != "t"}
    return _EVENT_DTYPES.get(topic, {})


def _frame(rows: list[dict[str, Any]], dtypes: dict[str, str | None], session: str, cut: bool) -> pd.DataFrame:
    """A tidy frame indexed by ``t``, with the schema's dtypes where the values allow them."""
    if rows:
        frame = pd.DataFrame.from_records(rows)
        times = frame.pop("t").astype("float64") if "t" in frame else np.full(len(frame), np.nan)
        frame.index = pd.Index(times, name="t")
        for name in dtypes:  # a field no row has (a log from before it was added): present, empty
            if name not in frame:
                frame[name] = np.nan if dtypes[name] == "float64" else None
    else:
        frame = pd.DataFrame(
            {name: pd.Series([], dtype=dtype or "object") for name, dtype in dtypes.items()},
            index=pd.Index([], dtype="float64", name="t"),
        )
    for name, dtype in dtypes.items():
        if name not in frame or dtype in (None, "str") or frame[name].dtype == dtype:
            continue
        column = frame[name]
        if dtype != "float64" and column.isna().any():
            continue  # an int or flag column with gaps (a field older logs lack): leave it as read
        # a value the schema did not promise: keep the column as read rather than fail
        with contextlib.suppress(TypeError, ValueError):
            frame[name] = column.astype(dtype)
    frame["session"] = session
    frame.attrs.update(session=session, cut=cut)
    return frame


ANSWER_OUTCOMES = pd.CategoricalDtype(OUTCOMES)
"""How a question ended (``harps/answer``'s ``answer``); a log from before don't-know, timeout and
unavailable were told apart says "null", read as ``no_answer``."""
RELATION_CATEGORIES = pd.CategoricalDtype(RELATION_NAMES)
"""A question's or statement's relation (``relation`` of ``harps/answer`` and ``harps/statement``)."""
UPDATE_CATEGORIES = pd.CategoricalDtype(BELIEF_UPDATES)
"""What caused a belief update (``harps/belief``'s ``update``)."""
LABEL_PROBABILITY_COLUMNS = tuple(f"p_{relation}" for relation in RELATIONS)
"""``label_probabilities`` as named columns (NaN for the mode question, which has no sketch)."""
TOP_ACTIONS_KEY = "harps/decision/top_actions"
_TOP_ACTION = re.compile(r"^(?P<action>.*): (?P<value>[-+0-9.eEnaif]+) \((?P<visits>\d+)\)$")


def _categorical(frame: pd.DataFrame, column: str, dtype: pd.CategoricalDtype, topic: str) -> None:
    if column not in frame:
        return
    values = frame[column]
    known = values.isna() | values.isin(dtype.categories)
    if not known.all():
        odd = values[~known].iloc[0]
        raise ForeignLogError(f"{topic}: {column} {odd!r} is not one of {', '.join(map(str, dtype.categories))}")
    frame[column] = values.astype(dtype)


def _top_actions(decisions: pd.DataFrame) -> pd.DataFrame:
    """Each decision's ranked actions as rows: ``decision``, ``rank`` (1 = best), ``action``, ``value``, ``visits``."""
    rows: list[dict[str, Any]] = []
    times: list[float] = []
    if "top_actions" in decisions and "index" in decisions:
        for t, index, ranked in zip(decisions.index, decisions["index"], decisions["top_actions"], strict=True):
            for rank, line in enumerate(ranked if isinstance(ranked, list) else [], start=1):
                m = _TOP_ACTION.match(str(line))
                rows.append(
                    {"decision": int(index), "rank": rank, "action": m["action"], "value": float(m["value"]),
                     "visits": int(m["visits"])}
                    if m
                    else {"decision": int(index), "rank": rank, "action": str(line), "value": np.nan, "visits": -1}
                )  # fmt: skip
                times.append(float(t))
    frame = pd.DataFrame(rows, columns=["decision", "rank", "action", "value", "visits"])
    frame.index = pd.Index(times, dtype="float64", name="t")
    return frame.astype({"decision": "int64", "rank": "int64", "value": "float64", "visits": "int64"})


def _tidy(frames: dict[str, pd.DataFrame], start_ns: int | None) -> None:
    """Closed sets as categoricals, lists of known meaning as named columns, the ranked actions as
    their own frame, and a ``log_time`` column (UTC datetimes on the log's clock) in every frame."""
    answers = frames.get(frame_key(AnswerGiven.TOPIC))
    if answers is not None and "answer" in answers:
        answers["answer"] = answers["answer"].replace("null", "no_answer")
        _categorical(answers, "answer", ANSWER_OUTCOMES, AnswerGiven.TOPIC)
    for kind in (AnswerGiven, StatementMade):
        frame = frames.get(frame_key(kind.TOPIC))
        if frame is None:
            continue
        _categorical(frame, "relation", RELATION_CATEGORIES, kind.TOPIC)
        if "label_probabilities" in frame:
            lists = frame.pop("label_probabilities")
            for i, column in enumerate(LABEL_PROBABILITY_COLUMNS):
                frame[column] = [
                    float(p[i]) if isinstance(p, list) and len(p) == len(RELATIONS) else np.nan for p in lists
                ]
    beliefs = frames.get(frame_key(BeliefSummary.TOPIC))
    if beliefs is not None:
        _categorical(beliefs, "update", UPDATE_CATEGORIES, BeliefSummary.TOPIC)
    decisions = frames.get(frame_key(Decision.TOPIC))
    if decisions is not None:
        top = _top_actions(decisions)
        top["session"] = decisions.attrs.get("session")
        top.attrs.update(decisions.attrs)
        frames[TOP_ACTIONS_KEY] = top
    for frame in frames.values():
        t = np.asarray(frame.index, dtype="float64")
        if start_ns is None:
            frame["log_time"] = pd.Series(pd.NaT, index=frame.index, dtype="datetime64[ns, UTC]")
        else:
            stamps = start_ns + np.round(np.nan_to_num(t, nan=0.0) * 1e9).astype("int64")
            frame["log_time"] = pd.to_datetime(stamps, unit="ns", utc=True)


def _metadata_fields(file: Path, raw: dict[str, str] | None) -> dict[str, Any]:
    """The ``harps.session`` metadata: ``seed`` and ``start_ns`` as ints, ``config`` and ``versions``
    as dicts parsed from their JSON; every other field stays the string the recorder wrote.
    :class:`ForeignLogError` when one of the four does not parse as what the recorder writes."""
    out: dict[str, Any] = dict.fromkeys(
        ("scenario", "scenario_name", "seed", "mode", "human", "planner", "config", "versions", "start_ns")
    )
    for name, value in (raw or {}).items():
        out[name] = value
        if name not in _JSON_INT_FIELDS and name not in _JSON_DICT_FIELDS:
            continue
        try:
            parsed = json.loads(value)
        except ValueError:
            parsed = None
        expected = int if name in _JSON_INT_FIELDS else dict
        if not isinstance(parsed, expected) or isinstance(parsed, bool):
            raise ForeignLogError(
                f"{file}: the {METADATA_NAME} metadata's {name!r} is {value[:40]!r}, expected "
                + ("a whole number" if expected is int else "a JSON object")
                + ": not a session log HARPS wrote"
            )
        out[name] = parsed
    return out


def load_session(path: str | Path) -> dict[str, pd.DataFrame]:
    """Every ``harps.*`` topic of a session log as a tidy frame, plus the belief grid, the log lines and a
    one-row ``"session"`` frame; see the module docstring for the keys, columns and what ``cut`` means.

    A cut file is read up to the cut. A missing, empty or non-MCAP file, or an MCAP file that is not a
    HARPS session log, raises :class:`SessionLogError`.
    """
    file = Path(path)
    handle = _open_checked(file)
    try:
        scan = _scan(handle)
    except ForeignLogError as exc:
        raise ForeignLogError(
            f"{file}: {exc}: not a session log HARPS wrote (or one from an incompatible version)"
        ) from None
    finally:
        handle.close()
    session = file.stem
    has_harps = any(topic.startswith(HARPS_PREFIX) for topic in scan.rows)
    if scan.data_end and scan.metadata is None and not has_harps:
        raise SessionLogError(
            f"{file}: an MCAP file, but not a HARPS session log (no {METADATA_NAME!r} metadata, no /harps/ topics)"
        )
    # Every message is in the data section, which DataEnd closes: a file cut in its summary or
    # footer (killed while closing) has lost only the index, so it is not truncated.
    truncated = not scan.data_end
    ended = bool(scan.rows.get(TrialEnded.TOPIC))
    cut = truncated or not ended or scan.damaged
    if scan.damaged:
        reason = scan.error or f"damaged: {scan.skipped} message(s) could not be decoded and were left out"
    elif truncated:
        reason = scan.error or "the file ends without its data end record (the session was killed or still runs)"
    elif not ended:
        reason = f"no {TrialEnded.TOPIC} message (the trial did not finish)"
    else:
        reason = ""

    # Console topics (camera, command, survey) only when the file has their channel.
    channel_topics = {c.topic for c in scan.channels.values()}
    topics = (
        set(scan.rows)
        | {k.TOPIC for k in EVENT_TYPES}
        | (channel_topics & set(_EVENT_DTYPES))
        | {GRID_TOPIC, LOG_TOPIC}
    )
    frames: dict[str, pd.DataFrame] = {}
    for topic in sorted(topics):
        frames[frame_key(topic)] = _frame(scan.rows.get(topic, []), _channel_dtypes(scan, topic), session, cut)
    try:
        _tidy(frames, scan.start_ns)
    except ForeignLogError as exc:
        raise ForeignLogError(f"{file}: {exc}: not a session log HARPS wrote") from None
    last_t = max((float(f.index.max()) for k, f in frames.items() if k.startswith("harps/") and len(f)), default=np.nan)
    info: dict[str, Any] = {
        "file": str(file),
        "session": session,
        "cut": cut,
        "truncated": truncated,
        "damaged": scan.damaged,
        "ended": ended,
        "footer": scan.footer,
        "cut_reason": reason,
        "messages": scan.messages,
        "skipped_messages": scan.skipped,
        "last_t": last_t,
        "topics": sorted(c.topic for c in scan.channels.values()),
        **_metadata_fields(file, scan.metadata),
    }
    meta = pd.DataFrame([info])
    meta.attrs.update(session=session, cut=cut)
    frames[SESSION_KEY] = meta
    return frames
