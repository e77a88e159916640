"""Scenario registry (after MuJoCo Playground ``registry.load(name)``): every entry is tested by tests
parametrised over the registry, so a new entry is tested the day it is added.

A scenario takes a chassis config, an optional soil and a dict of its own parameters (declared with
ranges, validated with clear errors) and returns a :class:`ScenarioResult`: scalar metrics, time (or
set-point) series, and side-view frames for animation. The CLI, the sweep engine and the GUI all call
the same ``run``.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from rcast_jax.core.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class Param:
    name: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str


@dataclasses.dataclass
class ScenarioResult:
    """Outcome of one scenario run.

    Attributes:
      metrics: scalar results (SI units, names end in the unit, e.g. ``max_step_m``).
      series: name -> 1-D or 2-D array over the series axis ``series['t']`` (time [s] or set point).
      frames: side-view animation data: ``{'t': (F,), 'body_xyz': (F, nbody, 3), 'body_names': [...],
        'parents': [...], 'wheel_bodies': [...], 'wheel_radius': r, 'terrain_xz': (K, 2)}`` or None.
      flag: None, or the reason the run diverged (NaN, runaway penetration, flipped over).
    """

    metrics: dict
    series: dict
    frames: dict | None = None
    flag: str | None = None


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    description: str
    params: tuple[Param, ...]
    needs_soil: bool
    runner: Callable  # (cfg, soil, params, progress) -> ScenarioResult

    def defaults(self) -> dict:
        return {p.name: p.default for p in self.params}

    def validate(self, params: dict | None, source: str = "<scenario>") -> dict:
        out = self.defaults()
        for k, v in (params or {}).items():
            spec = next((p for p in self.params if p.name == k), None)
            if spec is None:
                raise ConfigError(source, k, f"is not a parameter of scenario '{self.name}'",
                                  ", ".join(p.name for p in self.params))
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ConfigError(source, k, f"= {v!r} is not a number", f"[{spec.lo:g}, {spec.hi:g}] {spec.unit}") \
                    from None
            if not (spec.lo <= v <= spec.hi) or not np.isfinite(v):
                raise ConfigError(source, k, f"= {v:g} is out of range", f"[{spec.lo:g}, {spec.hi:g}] {spec.unit}")
            out[k] = v
        return out

    def run(self, cfg, soil=None, params: dict | None = None, progress=None) -> ScenarioResult:
        p = self.validate(params)
        if self.needs_soil and soil is None:
            raise ConfigError("<scenario>", "soil", f"is required by scenario '{self.name}'", "a soil")
        return self.runner(cfg, soil, p, progress)


_REGISTRY: dict[str, Callable[[], Scenario]] = {}


def register(factory: Callable[[], Scenario]) -> Callable[[], Scenario]:
    s = factory()
    _REGISTRY[s.name] = factory
    return factory


def names() -> tuple[str, ...]:
    _load_builtin()
    return tuple(_REGISTRY)


def get(name: str) -> Scenario:
    _load_builtin()
    if name not in _REGISTRY:
        raise ConfigError("<scenario>", name, "is not a known scenario", ", ".join(_REGISTRY))
    return _REGISTRY[name]()


def frames_from_xpos(rover_layout, mj_model, xpos: np.ndarray, t: np.ndarray, wheel_radius: float, terrain) -> dict:
    """Animation frames from body positions (F, nbody, 3)."""
    parents = [int(mj_model.body_parentid[i]) for i in range(mj_model.nbody)]
    return {"t": np.asarray(t), "body_xyz": np.asarray(xpos), "body_names": list(rover_layout.body_names),
            "parents": parents, "wheel_bodies": list(rover_layout.wheel_body), "wheel_radius": float(wheel_radius),
            "terrain_xz": np.asarray(terrain.vertices)}


_LOADED = False


def _load_builtin():
    global _LOADED
    if not _LOADED:
        _LOADED = True
        from rcast_jax.scenarios import builtin  # noqa: F401  (registers the built-in scenarios)
