"""Sweep files (TOML): family/base chassis, parameter ranges, sampling, soils, scenarios, ranking.

    name = "rb_example"
    chassis = "rb_val"                 # base config: name in configs/chassis or a TOML path
    samples = 10000
    sampling = "sobol"                 # grid | random | lhs | sobol
    seed = 0
    shard_size = 2048                  # optional fixed shard shape (default: chosen from the device's memory)
    soils = ["dry_sand", "lete_sand"]
    scenarios = ["step_climb", "flat_drive"]

    [parameters]                       # chassis field = [lo, hi]; vector components as field.x / .y / .z
    wheel_radius = [0.09, 0.16]
    "bogie_pivot.x" = [0.10, 0.30]

    [grid]                             # sampling = "grid" only: levels per parameter (default: even split)
    wheel_radius = 5

    [scenario.step_climb]              # scenario parameters (as in the scenario registry)
    mu = 0.7

    [ranking]
    objectives = ["step_climb.max_step_over_diameter:max", "flat_drive.speed_m_s:max", "mass_kg:min"]

Everything is checked before any compute starts; errors name the file, key and allowed values.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from rcast_jax.chassis.variants import check_range, setter
from rcast_jax.core.errors import ConfigError
from rcast_jax.core.tomlcfg import read_toml
from rcast_jax.scenarios.arrays import ARRAY_SCENARIOS as SWEEP_SCENARIOS

SAMPLINGS = ("grid", "random", "lhs", "sobol")


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    name: str
    source: str
    chassis: str
    samples: int
    sampling: str
    seed: int
    shard_size: int | None     # None: chosen from the device's memory
    soils: tuple
    scenarios: tuple
    parameters: tuple          # ((name, lo, hi), ...)
    grid_levels: tuple
    scenario_params: dict
    objectives: tuple          # ((column, 'max'|'min'), ...)

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("source")
        return d

    def config_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode()).hexdigest()[:16]


def apply(cfg, spec_params, values):
    """Chassis variant with the sampled values (validated: raises ConfigError for impossible geometry)."""
    from rcast_jax.chassis.variants import VariantSpace
    return VariantSpace(cfg, tuple(p[0] for p in spec_params)).config(values)


def load_sweep(path: str | Path) -> SweepSpec:
    from rcast_jax.chassis import load_chassis
    from rcast_jax.scenarios import registry
    from rcast_jax.terramechanics import soil_names

    t = read_toml(path)
    src = t.source
    name = t.string("name", default=Path(src).stem)
    chassis = t.string("chassis")
    try:
        base = load_chassis(chassis)
    except ConfigError as exc:
        raise ConfigError(src, "chassis", f"= {chassis!r} cannot be loaded: {exc}") from None
    samples = t.integer("samples", ge=1, le=10_000_000)
    sampling = t.string("sampling", default="sobol", choices=SAMPLINGS)
    seed = t.integer("seed", default=0, ge=0)
    shard = t.integer("shard_size", default=None, ge=1, le=1_000_000)
    soils = t.strings("soils", default=(), choices=soil_names())
    scenarios = t.strings("scenarios", choices=SWEEP_SCENARIOS)
    if not scenarios:
        raise ConfigError(src, "scenarios", "is empty", ", ".join(SWEEP_SCENARIOS))
    needs_soil = [s for s in scenarios if registry.get(s).needs_soil]
    if needs_soil and not soils:
        raise ConfigError(src, "soils", f"is empty but scenarios {needs_soil} need a soil", ", ".join(soil_names()))
    pt = t.table("parameters")
    params = []
    for pname in list(pt._data):
        lo, hi = pt.vector(pname, 2)
        if not lo < hi:
            raise ConfigError(src, f"parameters.{pname}", f"= [{lo:g}, {hi:g}] is not an increasing range", "[lo, hi], lo < hi")
        check_range(setter(base, pname, src), lo, hi, src)
        params.append((pname, lo, hi))
    if not params:
        raise ConfigError(src, "parameters", "is empty", "at least one chassis field = [lo, hi]")
    if sampling == "sobol" and len(params) > 16:
        raise ConfigError(src, "parameters", f"has {len(params)} entries", "at most 16 for Sobol sampling")
    gt = t.table("grid", required=False)
    levels = tuple(gt.integer(p[0], default=0, ge=0) for p in params) if sampling == "grid" else ()
    gt.finish()
    st = t.table("scenario", required=False)
    sparams = {}
    for sc in scenarios:
        sub = st.table(sc, required=False)
        raw = {k: sub.raw(k) for k in list(sub._data)}
        sparams[sc] = registry.get(sc).validate(raw, source=f"{src} [scenario.{sc}]")
        sub.finish()
    st.finish()
    rt = t.table("ranking", required=False)
    objectives = []
    for item in rt.strings("objectives", default=_default_objectives(scenarios)):
        col, _, sense = item.rpartition(":")
        if sense not in ("max", "min") or not col:
            raise ConfigError(src, "ranking.objectives", f"entry {item!r} is not COLUMN:max or COLUMN:min",
                              "e.g. 'step_climb.max_step_over_diameter:max'")
        objectives.append((col, sense))
    rt.finish()
    t.finish()
    return SweepSpec(name=name, source=src, chassis=chassis, samples=samples, sampling=sampling, seed=seed,
                     shard_size=shard, soils=tuple(soils), scenarios=tuple(scenarios), parameters=tuple(params),
                     grid_levels=levels, scenario_params=sparams, objectives=tuple(objectives))


def _default_objectives(scenarios) -> tuple:
    out = []
    if "step_climb" in scenarios:
        out.append("step_climb.max_step_over_diameter:max")
    if "flat_drive" in scenarios:
        out.append("flat_drive.speed_m_s:max")
    if "drawbar_pull" in scenarios:
        out.append("drawbar_pull.drawbar_pull_over_weight:max")
    if "slope_climb" in scenarios:
        out.append("slope_climb.max_slope_deg:max")
    out.append("mass_kg:min")
    return tuple(out)
