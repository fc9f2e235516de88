"""Frozen dataclasses from TOML tables, with errors that name the file, the key and what was expected.

A configuration class is a frozen dataclass whose fields have defaults and docstrings. Its
field types drive the conversion: ``float`` (an integer is accepted), ``int``, ``bool``,
``str``, ``tuple[float, float]``, ``tuple[tuple[float, float], ...]`` (points),
``tuple[tuple[int, int], ...]`` (pairs), a nested configuration class (a sub-table) and
``tuple[Class, ...]`` (an array of tables). Unknown keys are errors: a typo must not be
silently ignored and replaced by a default.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import stat
import tomllib
import typing
from pathlib import Path
from typing import Any, TypeVar

from harps.core.errors import ConfigError, SettingError

T = TypeVar("T")


MAX_CONFIG_BYTES = 4_000_000
"""Largest configuration file read (the embedded default scenario is about 8 kB)."""


def read_text_file(path: Path | str, what: str = "scenario TOML file", limit: int = MAX_CONFIG_BYTES) -> str:
    """A regular UTF-8 text file of at most ``limit`` bytes; :class:`ConfigError` naming it otherwise.

    Only a regular file is opened, so a path to a device or a pipe (``/dev/zero``) is refused
    instead of being read until memory runs out.
    """
    p = Path(path)
    try:
        info = p.stat()
        if p.is_dir():
            raise ConfigError(str(p), "", f"is a folder: give the path of a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(str(p), "", f"is not a regular file: give the path of a {what}")
        if info.st_size > limit:
            raise ConfigError(str(p), "", f"is {info.st_size:,} bytes; a {what} is at most {limit:,} bytes")
        with p.open("rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise ConfigError(str(p), "", f"no such file: give the path of a {what}") from None
    except OSError as exc:
        raise ConfigError(str(p), "", f"cannot be read ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(p), "", f"is not UTF-8 text (byte {exc.start}): save it as UTF-8") from None


def read_toml(path: Path | str) -> dict[str, Any]:
    """Parse a TOML file (read by :func:`read_text_file`); a syntax error becomes a :class:`ConfigError`."""
    text = read_text_file(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"not valid TOML ({exc})") from None


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _number(value: Any, source: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, where, f"expected a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ConfigError(source, where, f"expected a finite number, got {value!r}")
    return float(value)


def _convert(tp: Any, value: Any, source: str, where: str) -> Any:
    origin = typing.get_origin(tp)
    if tp is float:
        return _number(value, source, where)
    if tp is int or tp is bool or tp is str:
        return _plain(tp, value, source, where)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(source, where, f"expected a table, got {value!r}")
        return from_table(tp, value, source, where)
    if origin is tuple:
        return _array(typing.get_args(tp), value, source, where)
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(options) == 1:
            return _convert(options[0], value, source, where)
    raise TypeError(f"unsupported configuration field type {tp!r} at {where}")


def _plain(tp: type[int] | type[bool] | type[str], value: Any, source: str, where: str) -> Any:
    """``value`` as an ``int`` (never a bool), a ``bool`` or a ``str``: taken as it is, or refused."""
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, where, f"expected a whole number, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, where, f"expected true or false, got {value!r}")
        return value
    if not isinstance(value, str):
        raise ConfigError(source, where, f"expected a string, got {value!r}")
    return value


def _array(args: tuple[Any, ...], value: Any, source: str, where: str) -> tuple[Any, ...]:
    """``value`` as a ``tuple[args]``: any length for ``tuple[X, ...]``, else exactly one value per type."""
    if not isinstance(value, list):
        raise ConfigError(source, where, f"expected an array, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], v, source, f"{where}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        raise ConfigError(source, where, f"expected an array of {len(args)} values, got {value!r}")
    return tuple(_convert(a, v, source, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))


def from_table(cls: type[T], table: dict[str, Any], source: str, where: str = "") -> T:
    """An instance of the configuration class ``cls`` from a TOML table; missing keys take defaults."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    values: dict[str, Any] = {}
    retired: dict[str, str] = getattr(cls, "RETIRED_KEYS", {})
    for key, value in table.items():
        if key in retired:
            raise ConfigError(source, _join(where, key), f"no longer read: {retired[key]}; remove the key")
        if key not in fields:
            near = difflib.get_close_matches(key, list(fields), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(source, _join(where, key), f"unknown key{hint}; expected one of: {', '.join(fields)}")
        values[key] = _convert(hints[key], value, source, _join(where, key))
    for name, f in fields.items():
        if name not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(source, _join(where, name), "missing; this key is required")
    try:
        return cls(**values)
    except SettingError as exc:  # a __post_init__ check of the class itself
        raise ConfigError(source, where or cls.__name__, str(exc)) from None
