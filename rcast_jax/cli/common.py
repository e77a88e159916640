"""Helpers shared by CLI sub-commands."""
from __future__ import annotations

import os
from pathlib import Path

from rcast_jax.core.errors import ConfigError


def enable_x64(on: bool) -> None:
    import jax
    jax.config.update("jax_enable_x64", bool(on))


def out_dir(path: str) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(path, None, "exists and is not a directory", "a directory path for --out")
    p.mkdir(parents=True, exist_ok=True)
    return p


def positive(name: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise ConfigError("<command line>", name, f"= {text!r} is not a number", "> 0") from None
        if not v > 0:
            raise ConfigError("<command line>", name, f"= {text!r} is out of range", "> 0")
        return v
    return conv


def progress_enabled() -> bool:
    return os.environ.get("RCAST_PROGRESS", "1") != "0"
