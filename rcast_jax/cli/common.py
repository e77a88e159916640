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


def positive(name: str, unit: str = ""):
    """argparse type: a positive finite number (the message names the option and the allowed range)."""
    import argparse
    import math

    def positive_number(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a number; allowed: > 0 {unit}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is out of range; allowed: > 0 {unit}")
        return v
    return positive_number


def compile_cache(enabled: bool = True) -> str | None:
    """JAX's persistent compilation cache, on by default in a user cache folder: a second run of the same
    shapes (a discovery, a fit report, a sweep resumed) loads its programs instead of compiling them.
    ``RCAST_COMPILE_CACHE`` = 0 / off turns it off, a path chooses the folder (default
    ``$XDG_CACHE_HOME/rcast-jax/jax`` or ``~/.cache/rcast-jax/jax``); ``rcast --no-compile-cache`` too.
    Returns the folder in use (None: off)."""
    import jax
    v = os.environ.get("RCAST_COMPILE_CACHE", "").strip()
    if not enabled or v.lower() in ("0", "off", "false", "no"):
        return None
    if v and v.lower() not in ("1", "on", "true", "yes"):
        path = Path(v).expanduser()
    else:
        path = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rcast-jax" / "jax"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # a read-only home: run without the cache
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return str(path)


def progress_enabled() -> bool:
    return os.environ.get("RCAST_PROGRESS", "1") != "0"
