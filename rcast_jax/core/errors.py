"""Error types that name the file, key and allowed range of bad input."""
from __future__ import annotations

from pathlib import Path


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range.

    The message always names the file (or ``<built-in>``), the dotted key and what is allowed, e.g.::

        configs/chassis/x.toml: key 'wheels.radius' = -0.1 is out of range; allowed: > 0 [m]
    """

    def __init__(self, source: str | Path | None, key: str | None, problem: str, allowed: str | None = None):
        self.source = str(source) if source is not None else "<built-in>"
        self.key = key
        self.problem = problem
        self.allowed = allowed
        where = self.source if key is None else f"{self.source}: key '{key}'"
        msg = f"{where} {problem}"
        if allowed:
            msg += f"; allowed: {allowed}"
        super().__init__(msg)


class DataError(ValueError):
    """A data file (CSV) is malformed: the message names the file, row and column."""

    def __init__(self, source: str | Path, problem: str, row: int | None = None, column: str | None = None):
        self.source = str(source)
        self.row = row
        self.column = column
        parts = [self.source]
        if row is not None:
            parts.append(f"row {row}")
        if column is not None:
            parts.append(f"column '{column}'")
        super().__init__(", ".join(parts) + f": {problem}")
