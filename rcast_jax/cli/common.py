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


def progress_enabled() -> bool:
    return os.environ.get("RCAST_PROGRESS", "1") != "0"
