"""Config pieces shared by the chassis families: the header keys, the ``[wheels]`` table, the track check."""
from __future__ import annotations

from pathlib import Path

from rcast_jax.core.errors import ConfigError
from rcast_jax.core.tomlcfg import Table


def read_header(t: Table, family: str, default_name: str) -> tuple[str, str, float, float]:
    """(source, name, gravity, track) from the top level of a chassis table."""
    src = t.source
    t.string("family", choices=[family])
    name = t.string("name", default=Path(src).stem if src != "<built-in>" else default_name)
    gravity = t.number("gravity", default=9.81, gt=0.0, unit="m/s^2")
    track = t.number("track", gt=0.0, unit="m")
    return src, name, gravity, track


def read_wheels(t: Table) -> dict:
    """The ``[wheels]`` table as config fields (wheel_radius, wheel_width, wheel_mass, grousers, grouser_height)."""
    w = t.table("wheels")
    radius = w.number("radius", gt=0.0, unit="m")
    out = dict(wheel_radius=radius, wheel_width=w.number("width", gt=0.0, unit="m"),
               wheel_mass=w.number("mass", gt=0.0, unit="kg"),
               grousers=w.integer("grousers", default=0, ge=0, le=200),
               grouser_height=w.number("grouser_height", default=0.0, ge=0.0, lt=radius, unit="m"))
    w.finish()
    return out


def check_track(cfg) -> None:
    """The two wheel sides must not overlap: track > wheel width."""
    if cfg.track <= cfg.wheel_width:
        raise ConfigError(cfg.source, "track", f"= {cfg.track:g} m leaves the two wheel sides overlapping "
                          f"(wheels.width = {cfg.wheel_width:g} m)", f"> wheels.width = {cfg.wheel_width:g} m")


def check_grousers(cfg) -> None:
    """Grousers stand on the rim: 0 <= grouser height < wheel radius (also when a sweep varies both)."""
    if not 0.0 <= cfg.grouser_height < cfg.wheel_radius:
        raise ConfigError(cfg.source, "wheels.grouser_height", f"= {cfg.grouser_height:g} m is out of range",
                          f">= 0 and < wheels.radius = {cfg.wheel_radius:g} m")
