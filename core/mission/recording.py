"""Session logs: every event on its topic in an MCAP file, crash-safe, Foxglove-ready.

Messages are JSON with JSON-schema channels. Our own events use ``harps.*`` schemas generated
from the event dataclasses (:mod:`harps.core.mission.events`); where a Foxglove well-known schema fits, the
recorder writes it too, so a log opens in Foxglove Studio: the drone as ``foxglove.LocationFix``
on ``/drone/fix``, the belief heatmap as ``foxglove.Grid`` on ``/belief/grid``, the 3D scene as
``foxglove.SceneUpdate`` (the roads and every sketch on ``/scene/map``, the drone and its sensor
cone on ``/scene/drone``, the true target on ``/scene/target``), and a readable line per event
as ``foxglove.Log`` on ``/log``. ``log_time`` is the wall-clock start of the session plus the
simulated time, so the file replays at simulated pace; the simulated seconds are in every
payload (``t``), and every Foxglove message's ``timestamp`` is its ``log_time``.

Every scene message is whole on its own: a player that seeks shows only the latest message of
each topic before that moment, so ``/scene/map`` carries all the roads and every sketch so far
each time it is written (at the start and on every sketch), and the drone and the target each
have a topic of their own.

Crash safety: chunks are small (``chunk_size``, 4 KiB by default: about five simulated seconds of a
trial) and the file is unbuffered, so a file cut by SIGKILL loses at most the open chunk; the
analysis reads such a file sequentially up to the cut. :meth:`Recorder.close` (on SIGTERM or
SIGHUP too, through the caller's handler) writes the summary and the index.
"""

from __future__ import annotations

import base64
import json
import math
import types
import typing
from dataclasses import fields
from importlib import resources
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
    Truth,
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
    # to the millimetre: the scene repeats the drone every second, and 17 digits would double it
    return {"x": round(float(x), 3), "y": round(float(y), 3), "z": round(float(z), 3)}


_IDENTITY_POSE = {"position": _vec(), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


FOXGLOVE_SCHEMAS: dict[str, dict[str, Any]] = {
    f"foxglove.{name}": json.loads(
        (resources.files("harps.core.mission") / "foxglove_schemas" / f"{name}.json").read_text()
    )
    for name in ("LocationFix", "Grid", "SceneUpdate", "Log")
}
"""Foxglove's published JSON schemas of the messages the logs carry, embedded in every file whole
(descriptions, ``required`` and every field), as ``foxglove_schemas/README.md`` says where from."""

FOXGLOVE_TOPICS = {
    "/drone/fix": "foxglove.LocationFix",
    "/scene/map": "foxglove.SceneUpdate",
    "/scene/drone": "foxglove.SceneUpdate",
    "/scene/target": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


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


def _pose(x: float, y: float, yaw: float = 0.0) -> dict[str, Any]:
    """A pose at (x, y) on the map, turned ``yaw`` radians anticlockwise from east about the vertical."""
    return {
        "position": _vec(x, y),
        "orientation": {"x": 0.0, "y": 0.0, "z": round(math.sin(yaw / 2.0), 6), "w": round(math.cos(yaw / 2.0), 6)},
    }


def _rgba(color: tuple[float, float, float], alpha: float = 1.0) -> dict[str, float]:
    return {"r": color[0], "g": color[1], "b": color[2], "a": alpha}


def _entity(entity_id: str, stamp_ns: int, **primitives: list[dict[str, Any]]) -> dict[str, Any]:
    """A ``foxglove.SceneEntity`` in the map frame holding ``primitives`` (lists by kind).

    Foxglove's schema requires every primitive list, even the ones an entity does not use.
    """
    return {
        "timestamp": foxglove_time(stamp_ns),
        "frame_id": "map",
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        **{kind: primitives.get(kind, []) for kind in _PRIMITIVES},
    }


LINE_LOOP, LINE_LIST = 1, 2
"""``foxglove.LinePrimitive`` types used: a closed loop, and a segment per pair of points."""


def _line(kind: int, points: list[dict[str, float]], color: tuple[float, float, float]) -> dict[str, Any]:
    """A ``foxglove.LinePrimitive`` of map points."""
    return {
        "type": kind,
        "pose": _IDENTITY_POSE,
        "thickness": 2.0,
        "scale_invariant": True,
        "points": points,
        "color": _rgba(color),
        "colors": [],
        "indices": [],
    }


def _sketch_entity(label: str, stamp_ns: int, flat: list[float]) -> dict[str, Any]:
    """A sketch: its reduced polygon as a closed loop, labelled at its centre."""
    points = [_vec(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]
    cx = sum(p["x"] for p in points) / len(points)
    cy = sum(p["y"] for p in points) / len(points)
    text = {
        "pose": _pose(cx, cy),
        "billboard": True,
        "font_size": 14.0,
        "scale_invariant": True,
        "color": _rgba((1.0, 1.0, 1.0)),
        "text": label,
    }
    return _entity(f"sketch-{label}", stamp_ns, lines=[_line(LINE_LOOP, points, SKETCH_COLOR)], texts=[text])


ROAD_COLOR = (0.6, 0.6, 0.6)
SKETCH_COLOR = (1.0, 0.8, 0.2)
DRONE_COLOR = (1.0, 0.2, 0.9)
TARGET_COLOR = (1.0, 0.25, 0.2)


def drone_scene(stamp_ns: int, drone: DroneState, cone: tuple[float, float] | None) -> dict[str, Any]:
    """The drone as an arrow along its heading and, with ``cone`` (width in degrees, range in
    metres), its sensor's view cone as a translucent triangle: a whole ``foxglove.SceneUpdate``."""
    yaw = math.radians(90.0 - drone.heading_deg)  # a compass bearing, as an angle from east
    arrow = {
        "pose": _pose(drone.x, drone.y, yaw),
        "shaft_length": 18.0,
        "shaft_diameter": 5.0,
        "head_length": 12.0,
        "head_diameter": 12.0,
        "color": _rgba(DRONE_COLOR),
    }
    triangles = []
    if cone is not None:
        half, reach = math.radians(cone[0] / 2.0), cone[1]
        corners = [_vec(0.0, 0.0)] + [_vec(reach * math.cos(a), reach * math.sin(a)) for a in (-half, half)]
        triangles.append(
            {"pose": _pose(drone.x, drone.y, yaw), "points": corners, "color": _rgba(DRONE_COLOR, 0.25),
             "colors": [], "indices": []}
        )  # fmt: skip
    return {"deletions": [], "entities": [_entity("drone", stamp_ns, arrows=[arrow], triangles=triangles)]}


def target_scene(stamp_ns: int, truth: Truth) -> dict[str, Any]:
    """The true target as a sphere: a whole ``foxglove.SceneUpdate``."""
    sphere = {
        "pose": _pose(truth.target_x, truth.target_y),
        "size": _vec(15.0, 15.0, 15.0),
        "color": _rgba(TARGET_COLOR),
    }
    return {"deletions": [], "entities": [_entity("target", stamp_ns, spheres=[sphere])]}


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
    ``roads`` (node array, edge array) are drawn on ``/scene/map``, and ``cone`` (the sensor's
    width in degrees and detection range in metres) beside the drone on ``/scene/drone``. ``console`` adds the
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
        cone: tuple[float, float] | None = None,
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
        # The roads as one line list (a segment per pair of points), made once: every map repeats it.
        self._road_points = (
            None
            if roads is None
            else [_vec(float(roads[0][i][0]), float(roads[0][i][1])) for a, b in roads[1] for i in (int(a), int(b))]
        )
        self._cone = cone
        self._sketches: dict[str, list[float]] = {}
        """Every sketch so far (label -> flat vertices), for the whole map each ``/scene/map`` carries."""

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

    def _add(self, topic: str, stamp: int, payload: dict[str, Any]) -> None:
        """One message on ``topic`` at ``stamp`` on the log's clock."""
        self._writer.add_message(
            self._channels[topic],
            log_time=stamp,
            data=json.dumps(payload).encode(),
            publish_time=stamp,
            sequence=self._sequence,
        )
        self._sequence += 1

    def _write_map(self, stamp: int) -> None:
        """The whole map on ``/scene/map``: every road and every sketch so far."""
        entities = [] if self._road_points is None else [
            _entity("roads", stamp, lines=[_line(LINE_LIST, self._road_points, ROAD_COLOR)])
        ]  # fmt: skip
        entities += [_sketch_entity(label, stamp, vertices) for label, vertices in self._sketches.items()]
        self._add("/scene/map", stamp, {"deletions": [], "entities": entities})

    def write(self, event: Event) -> None:
        """Log ``event`` on its topic, with its Foxglove companions."""
        if self._closed:
            raise RuntimeError(f"{self.path}: the log is closed")
        stamp = log_clock_ns(self._start_ns, event.t)
        self._add(event.TOPIC, stamp, belief_grid(event, stamp) if isinstance(event, BeliefGrid) else event.message())
        if isinstance(event, DroneState):
            self._add("/drone/fix", stamp, location_fix(stamp, event.x, event.y))
            self._add("/scene/drone", stamp, drone_scene(stamp, event, self._cone))
        elif isinstance(event, Truth):
            self._add("/scene/target", stamp, target_scene(stamp, event))
        elif isinstance(event, TrialStarted):
            self._write_map(stamp)
        elif isinstance(event, SketchAdded):
            self._sketches[event.label] = event.vertices
            self._write_map(stamp)
        line = _log_line(event)
        if line is not None:
            level = 3 if isinstance(event, TrialEnded) and not event.captured else 2  # WARNING / INFO
            self._add(
                "/log",
                stamp,
                {
                    "timestamp": foxglove_time(stamp),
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
            self._writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish is unannotated
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
