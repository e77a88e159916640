"""Strict TOML reading: every key is declared, typed and range-checked, unknown keys are errors.

Usage::

    root = read_toml(path)                 # -> Table
    wheels = root.table("wheels")
    r = wheels.number("radius", gt=0.0, unit="m")
    wheels.finish()                        # unknown keys in [wheels] -> ConfigError
    root.finish()

Every error is a :class:`~rcast_jax.core.errors.ConfigError` naming the file, the dotted key and the
allowed range.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Iterable, Sequence

from rcast_jax.core.errors import ConfigError

_MISSING = object()


def _range_text(gt=None, ge=None, lt=None, le=None, unit="") -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    text = " and ".join(parts) if parts else "any finite number"
    return text + (f" [{unit}]" if unit else "")


class Table:
    """A TOML table being read; remembers which keys were consumed."""

    def __init__(self, data: dict[str, Any], source: str, prefix: str = ""):
        self._data = data
        self.source = source
        self.prefix = prefix
        self._used: set[str] = set()

    # -- helpers ---------------------------------------------------------------------------------
    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def error(self, name: str | None, problem: str, allowed: str | None = None) -> ConfigError:
        return ConfigError(self.source, None if name is None else self.key(name), problem, allowed)

    def has(self, name: str) -> bool:
        return name in self._data

    def _get(self, name: str, default: Any, kind: str) -> Any:
        self._used.add(name)
        if name not in self._data:
            if default is _MISSING:
                raise self.error(name, "is missing", kind)
            return default
        return self._data[name]

    # -- typed readers ---------------------------------------------------------------------------
    def number(self, name: str, default: Any = _MISSING, *, gt=None, ge=None, lt=None, le=None,
               unit: str = "") -> float:
        allowed = _range_text(gt, ge, lt, le, unit)
        value = self._get(name, default, f"a number, {allowed}")
        if value is default and default is not _MISSING:
            return value
        return self._check_number(name, value, allowed, gt, ge, lt, le)

    def _check_number(self, name, value, allowed, gt, ge, lt, le, label=None) -> float:
        label = label or name
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(label, f"= {value!r} is not a number", allowed)
        v = float(value)
        if not math.isfinite(v):
            raise self.error(label, f"= {value!r} is not finite", allowed)
        if (gt is not None and not v > gt) or (ge is not None and not v >= ge) or \
           (lt is not None and not v < lt) or (le is not None and not v <= le):
            raise self.error(label, f"= {value!r} is out of range", allowed)
        return v

    def integer(self, name: str, default: Any = _MISSING, *, ge=None, le=None) -> int:
        allowed = "an integer" + (f" >= {ge}" if ge is not None else "") + (f" <= {le}" if le is not None else "")
        value = self._get(name, default, allowed)
        if value is default and default is not _MISSING:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"= {value!r} is not an integer", allowed)
        if (ge is not None and value < ge) or (le is not None and value > le):
            raise self.error(name, f"= {value!r} is out of range", allowed)
        return int(value)

    def vector(self, name: str, length: int, default: Any = _MISSING, *, gt=None, ge=None, lt=None,
               le=None, unit: str = "") -> tuple[float, ...]:
        allowed = f"a list of {length} numbers, each {_range_text(gt, ge, lt, le, unit)}"
        value = self._get(name, default, allowed)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.error(name, f"= {value!r} is not a list of {length} numbers", allowed)
        return tuple(self._check_number(name, v, allowed, gt, ge, lt, le) for v in value)

    def string(self, name: str, default: Any = _MISSING, *, choices: Iterable[str] | None = None) -> str:
        choices = list(choices) if choices is not None else None
        allowed = ("one of " + ", ".join(repr(c) for c in choices)) if choices else "a string"
        value = self._get(name, default, allowed)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"= {value!r} is not a string", allowed)
        if choices is not None and value not in choices:
            raise self.error(name, f"= {value!r} is not allowed", allowed)
        return value

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        value = self._get(name, default, "true or false")
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, bool):
            raise self.error(name, f"= {value!r} is not a boolean", "true or false")
        return value

    def strings(self, name: str, default: Any = _MISSING, *, choices: Sequence[str] | None = None) -> tuple[str, ...]:
        allowed = "a list of strings" + (f" from {', '.join(choices)}" if choices else "")
        value = self._get(name, default, allowed)
        if value is default and default is not _MISSING:
            return tuple(value)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"= {value!r} is not a list of strings", allowed)
        if choices is not None:
            for v in value:
                if v not in choices:
                    raise self.error(name, f"contains unknown entry {v!r}", allowed)
        return tuple(value)

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        return self._get(name, default, "a value")

    def table(self, name: str, required: bool = True) -> "Table":
        self._used.add(name)
        if name not in self._data:
            if required:
                raise self.error(name, "is missing (a [table] is required)", f"a table [{self.key(name)}]")
            return Table({}, self.source, f"{self.key(name)}.")
        value = self._data[name]
        if not isinstance(value, dict):
            raise self.error(name, f"= {value!r} is not a table", f"a table [{self.key(name)}]")
        return Table(value, self.source, f"{self.key(name)}.")

    def finish(self) -> None:
        """Raise on keys that were present but never read (typos, unsupported options)."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            known = sorted(self._used)
            raise self.error(unknown[0], "is not a known key", "keys here: " + ", ".join(known) if known else None)


def read_toml(path: str | Path) -> Table:
    """Parse a TOML file into a strict :class:`Table`; syntax errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(path, None, "does not exist or is not a file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, None, f"is not valid TOML ({exc})") from None
    return Table(data, str(path))


def table_from_dict(data: dict[str, Any], source: str = "<built-in>") -> Table:
    return Table(data, source)
