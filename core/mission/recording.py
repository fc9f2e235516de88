"""Session logs: every event on its topic in an MCAP file, crash-safe, Foxglove-ready.

Messages are JSON with JSON-schema channels. Our own events use ``harps.*`` schemas generated
from the event dataclasses (:mod:`harps.core.mission.events`); where a Foxglove well-known schema fits, the
recorder writes it too, so a log opens in Foxglove Studio: the drone as ``foxglove.LocationFix``
on ``/drone/fix``, the belief heatmap as ``foxglove.Grid`` on ``/belief/grid``, roads and sketches
as ``foxglove.SceneUpdate`` on ``/scene``, and a readable line per event as ``foxglove.Log`` on
``/log``. ``log_time`` is the wall-clock start of the session plus the simulated time, so the
file replays at simulated pace; the simulated seconds are in every payload (``t``).

Crash safety: chunks are small (``chunk_size``, 4 KiB by default: about five simulated seconds of a
trial) and the file is unbuffered, so a file cut by SIGKILL loses at most the open chunk; the
analysis reads such a file sequentially up to the cut. :meth:`Recorder.close` (on SIGTERM or
SIGHUP too, through the caller's handler) writes the summary and the index.
"""

from __future__ import annotations

import base64
import json
import math
import platform
import types
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import Writer

from harps.core.errors import SettingError
from harps.core.mission.events import (
    CONSOLE_EVENT_TYPES,
    EVENT_TYPES,
    BeliefGrid,
    DroneState,
    Event,
    SketchAdded,
    TrialEnded,
    TrialStarted,
)

MAX_CHUNK_BYTES = 256 * 1024
DEFAULT_CHUNK_BYTES = 4 * 1024
PROFILE = "harps"
METADATA_NAME = "harps.session"
ORIGIN_LAT_LON = (40.0150, -105.2705)
"""Where the map's south-west corner is put for ``foxglove.LocationFix`` (Boulder, CO)."""

_METRES_PER_DEG_LAT = 111_320.0


def _json_type(hint: Any) -> dict[str, Any]:
    """The JSON-schema type of a field annotation (numbers, strings, flags and flat lists)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        parts = [a for a in typing.get_args(hint) if a is not type(None)]
        inner = _json_type(parts[0])
        return {"type": [inner["type"], "null"], **{k: v for k, v in inner.items() if k != "type"}}
    if origin is list:
        (item,) = typing.get_args(hint)
        return {"type": "array", "items": _json_type(item)}
    simple = {float: "number", int: "integer", str: "string", bool: "boolean"}
    if hint in simple:
        return {"type": simple[hint]}
    raise TypeError(f"no JSON-schema type for {hint!r}")


def event_schema(kind: type[Event]) -> dict[str, Any]:
    """The ``harps.*`` JSON schema of an event class, from its dataclass fields."""
    hints = typing.get_type_hints(kind)
    props = {f.name: _json_type(hints[f.name]) for f in fields(kind)}
    return {"title": kind.SCHEMA, "type": "object", "properties": props, "required": list(props)}


def foxglove_time(stamp_ns: int) -> dict[str, int]:
    """A ``foxglove`` time from nanoseconds since the epoch (the log's clock: its ``log_time``)."""
    return {"sec": stamp_ns // 1_000_000_000, "nsec": stamp_ns % 1_000_000_000}


def log_clock_ns(start_ns: int, t: float) -> int:
    """The log's clock at simulated time ``t``: the session's wall-clock start plus ``t``, to the
    nearest nanosecond (every message's ``log_time``, and the stamp inside Foxglove messages)."""
    return int(start_ns) + int(round(t * 1e9))


def _vec(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


_IDENTITY_POSE = {"position": _vec(), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _object(props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "properties": props}


_TIME_SCHEMA = _object({"sec": {"type": "integer"}, "nsec": {"type": "integer"}})
_VEC_SCHEMA = _object({k: {"type": "number"} for k in "xyz"})
_POSE_SCHEMA = _object({"position": _VEC_SCHEMA, "orientation": _object({k: {"type": "number"} for k in "xyzw"})})
_COLOR_SCHEMA = _object({k: {"type": "number"} for k in "rgba"})

FOXGLOVE_SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.LocationFix": {
        "title": "foxglove.LocationFix",
        **_object(
            {
                "timestamp": _TIME_SCHEMA,
                "frame_id": {"type": "string"},
                "latitude": {"type": "number"},
                "longitude": {"type": "number"},
                "altitude": {"type": "number"},
                "position_covariance": {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9},
                "position_covariance_type": {"type": "integer"},
            }
        ),
    },
    "foxglove.Grid": {
        "title": "foxglove.Grid",
        **_object(
            {
                "timestamp": _TIME_SCHEMA,
                "frame_id": {"type": "string"},
                "pose": _POSE_SCHEMA,
                "column_count": {"type": "integer"},
                "cell_size": _object({"x": {"type": "number"}, "y": {"type": "number"}}),
                "row_stride": {"type": "integer"},
                "cell_stride": {"type": "integer"},
                "fields": {
                    "type": "array",
                    "items": _object(
                        {"name": {"type": "string"}, "offset": {"type": "integer"}, "type": {"type": "integer"}}
                    ),
                },
                "data": {"type": "string", "contentEncoding": "base64"},
            }
        ),
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate",
        **_object(
            {
                "deletions": {"type": "array"},
                "entities": {
                    "type": "array",
                    "items": _object(
                        {
                            "timestamp": _TIME_SCHEMA,
                            "frame_id": {"type": "string"},
                            "id": {"type": "string"},
                            "lifetime": _TIME_SCHEMA,
                            "frame_locked": {"type": "boolean"},
                            "lines": {
                                "type": "array",
                                "items": _object(
                                    {
                                        "type": {"type": "integer"},
                                        "pose": _POSE_SCHEMA,
                                        "thickness": {"type": "number"},
                                        "scale_invariant": {"type": "boolean"},
                                        "points": {"type": "array", "items": _VEC_SCHEMA},
                                        "color": _COLOR_SCHEMA,
                                    }
                                ),
                            },
                            "texts": {
                                "type": "array",
                                "items": _object(
                                    {
                                        "pose": _POSE_SCHEMA,
                                        "billboard": {"type": "boolean"},
                                        "font_size": {"type": "number"},
                                        "scale_invariant": {"type": "boolean"},
                                        "color": _COLOR_SCHEMA,
                                        "text": {"type": "string"},
                                    }
                                ),
                            },
                        }
                    ),
                },
            }
        ),
    },
    "foxglove.Log": {
        "title": "foxglove.Log",
        **_object(
            {
                "timestamp": _TIME_SCHEMA,
                "level": {"type": "integer"},
                "message": {"type": "string"},
                "name": {"type": "string"},
                "file": {"type": "string"},
                "line": {"type": "integer"},
            }
        ),
    },
}
"""The parts of Foxglove's well-known JSON schemas our messages use."""

FOXGLOVE_TOPICS = {"/drone/fix": "foxglove.LocationFix", "/scene": "foxglove.SceneUpdate", "/log": "foxglove.Log"}


def location_fix(stamp_ns: int, x: float, y: float) -> dict[str, Any]:
    """A map position as a ``foxglove.LocationFix`` (equirectangular around :data:`ORIGIN_LAT_LON`),
    stamped ``stamp_ns`` on the log's clock."""
    lat0, lon0 = ORIGIN_LAT_LON
    lat = lat0 + y / _METRES_PER_DEG_LAT
    lon = lon0 + x / (_METRES_PER_DEG_LAT * math.cos(math.radians(lat0)))
    return {
        "timestamp": foxglove_time(stamp_ns),
        "frame_id": "map",
        "latitude": lat,
        "longitude": lon,
        "altitude": 0.0,
        "position_covariance": [0.0] * 9,
        "position_covariance_type": 0,
    }


def belief_grid(event: BeliefGrid, stamp_ns: int) -> dict[str, Any]:
    """The belief heatmap as a ``foxglove.Grid`` (float32 probabilities, rows from the south edge),
    stamped ``stamp_ns`` on the log's clock."""
    data = np.asarray(event.values, dtype="<f4").tobytes()
    return {
        "timestamp": foxglove_time(stamp_ns),
        "frame_id": "map",
        "pose": _IDENTITY_POSE,
        "column_count": event.columns,
        "cell_size": {"x": event.cell_m, "y": event.cell_m},
        "row_stride": 4 * event.columns,
        "cell_stride": 4,
        "fields": [{"name": "probability", "offset": 0, "type": 7}],  # 7 = FLOAT32
        "data": base64.b64encode(data).decode("ascii"),
    }


def _polyline(
    entity_id: str, stamp_ns: int, flat: list[float], color: tuple[float, float, float], label: str = ""
) -> dict[str, Any]:
    points = [_vec(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]
    texts = []
    if label and points:
        cx = sum(p["x"] for p in points) / len(points)
        cy = sum(p["y"] for p in points) / len(points)
        texts.append(
            {
                "pose": {**_IDENTITY_POSE, "position": _vec(cx, cy)},
                "billboard": True,
                "font_size": 14.0,
                "scale_invariant": True,
                "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
                "text": label,
            }
        )
    return {
        "timestamp": foxglove_time(stamp_ns),
        "frame_id": "map",
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        # Foxglove's schema requires every primitive list, even the ones an entity does not use.
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "triangles": [],
        "models": [],
        "lines": [
            {
                "type": 1 if label else 0,
                "pose": _IDENTITY_POSE,
                "thickness": 2.0,
                "scale_invariant": True,
                "points": points,
                "color": {"r": color[0], "g": color[1], "b": color[2], "a": 1.0},
                "colors": [],
                "indices": [],
            }
        ],
        "texts": texts,
    }


def _log_line(event: Event) -> str | None:
    """A readable line for the events an operator would want in a log view."""
    m = event.message()
    name = type(event).__name__
    if name == "Decision":
        ask = f", asks {m['question']!r}" if m["question"] else ""
        how = f"{m['source']}, {m['simulations']} sims"
        return f"decision {m['index']}: fly {m['node']} -> {m['destination']}{ask} ({how})"
    if name == "AnswerGiven":
        return f"answer to {m['text']!r}: {m['answer']} after {m['latency_s']:.1f} s"
    if name == "StatementMade":
        return f"statement ({m['source']}): {m['text']}"
    if name == "SketchAdded":
        return f"sketch ({m['source']}): {m['label']} (codebook v{m['codebook_version']})"
    if name == "SketchRetired":
        return f"no more questions about {m['label']} (codebook v{m['codebook_version']})"
    if name == "TrialStarted":
        return f"trial started: mode {m['mode']}, planner {m['planner']}, human {m['human']}, seed {m['seed']}"
    if name == "TrialEnded":
        return f"trial ended: {m['reason']} at {event.t:.1f} s"
    return None


class _UnbufferedFile:
    """A file the MCAP writer writes straight through to the OS (it would buffer a raw file itself).

    Each chunk reaches the OS as soon as the writer finishes it, so SIGKILL loses at most the
    chunk being built.
    """

    def __init__(self, path: Path) -> None:
        self._raw = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in close()
        self._position = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = self._raw.write(view) or 0
            view = view[written:]
            self._position += written
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._raw.close()


class Recorder:
    """Writes a session's events to one MCAP file; use as a context manager or call :meth:`close`.

    ``metadata`` (scenario, seed, configuration, versions) goes into one metadata record; values
    that are not strings are stored as JSON. ``start_ns`` is the wall-clock start of the session
    (also recorded in the metadata).
    ``roads`` (node array, edge array) are drawn once on ``/scene``. ``console`` adds the
    channels of the console's own events (commands, camera switches, surveys).
    """

    def __init__(
        self,
        path: str | Path,
        metadata: dict[str, Any],
        start_ns: int,
        *,
        roads: tuple[np.ndarray, np.ndarray] | None = None,
        chunk_size: int = DEFAULT_CHUNK_BYTES,
        console: bool = False,
    ) -> None:
        if not 0 < chunk_size <= MAX_CHUNK_BYTES:
            raise SettingError(f"chunk_size must lie in 1..{MAX_CHUNK_BYTES} bytes, got {chunk_size}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = _UnbufferedFile(self.path)
        self._writer = Writer(self._file, chunk_size=chunk_size)  # type: ignore[arg-type]  # a file-like object
        self._writer.start(profile=PROFILE, library="harps")
        self._start_ns = int(start_ns)
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self._closed = False
        self._roads = roads
        schemas: dict[str, int] = {}
        for name, schema in FOXGLOVE_SCHEMAS.items():
            schemas[name] = self._writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
        for kind in EVENT_TYPES + (CONSOLE_EVENT_TYPES if console else ()):
            if kind.SCHEMA not in schemas:
                schemas[kind.SCHEMA] = self._writer.register_schema(
                    kind.SCHEMA, "jsonschema", json.dumps(event_schema(kind)).encode()
                )
            self._channels.setdefault(
                kind.TOPIC, self._writer.register_channel(kind.TOPIC, "json", schemas[kind.SCHEMA])
            )
        for topic, schema_name in FOXGLOVE_TOPICS.items():
            self._channels[topic] = self._writer.register_channel(topic, "json", schemas[schema_name])
        record = {"start_ns": str(self._start_ns), **metadata}
        self._writer.add_metadata(
            METADATA_NAME, {k: v if isinstance(v, str) else json.dumps(v) for k, v in record.items()}
        )

    @property
    def closed(self) -> bool:
        """True once the file is finished."""
        return self._closed

    def _add(self, topic: str, t: float, payload: dict[str, Any]) -> None:
        stamp = log_clock_ns(self._start_ns, t)
        self._writer.add_message(
            self._channels[topic],
            log_time=stamp,
            data=json.dumps(payload).encode(),
            publish_time=stamp,
            sequence=self._sequence,
        )
        self._sequence += 1

    def write(self, event: Event) -> None:
        """Log ``event`` on its topic, with its Foxglove companions."""
        if self._closed:
            raise RuntimeError(f"{self.path}: the log is closed")
        if isinstance(event, BeliefGrid):
            self._add(event.TOPIC, event.t, belief_grid(event, log_clock_ns(self._start_ns, event.t)))
        else:
            self._add(event.TOPIC, event.t, event.message())
        if isinstance(event, DroneState):
            self._add("/drone/fix", event.t, location_fix(log_clock_ns(self._start_ns, event.t), event.x, event.y))
        elif isinstance(event, TrialStarted) and self._roads is not None:
            nodes, edges = self._roads
            entities = [
                _polyline(f"road-{i}", log_clock_ns(self._start_ns, event.t), [*nodes[a], *nodes[b]], (0.6, 0.6, 0.6))
                for i, (a, b) in enumerate(edges)
            ]
            self._add("/scene", event.t, {"deletions": [], "entities": entities})
        elif isinstance(event, SketchAdded):
            stamp = log_clock_ns(self._start_ns, event.t)
            entity = _polyline(f"sketch-{event.label}", stamp, event.vertices, (1.0, 0.8, 0.2), event.label)
            self._add("/scene", event.t, {"deletions": [], "entities": [entity]})
        line = _log_line(event)
        if line is not None:
            level = 3 if isinstance(event, TrialEnded) and not event.captured else 2  # WARNING / INFO
            self._add(
                "/log",
                event.t,
                {
                    "timestamp": foxglove_time(log_clock_ns(self._start_ns, event.t)),
                    "level": level,
                    "message": line,
                    "name": "harps.session",
                    "file": "",
                    "line": 0,
                },
            )

    def close(self) -> None:
        """Finish the file (summary and index). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def versions() -> dict[str, str]:
    """Versions of the software behind a log, for its metadata record."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for package in ("harps", "numpy", "numba", "mcap"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "unknown"
    return out
