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

    [optimize]                         # rcast optimize only (a sweep ignores it): see rcast_jax.design.optimize
    objective = "drawbar_pull.drawbar_pull_over_weight:max"   # one column (soil columns: mean over the soils)
    constraints = ["step_quasistatic.mu_needed <= 0.6", "tipover.tipover_min_deg >= 30"]
    starts = 16                        # optimised at once, from Sobol points of the space
    steps = 40
    learning_rate = 0.05               # step in units of each parameter's range; schedule = "constant" | "cosine"
    screen = 0                         # > 0: Sobol points evaluated first, the starts are the best of them
    checks = ["step_climb"]            # scenarios run on the final designs only (besides the file's scenarios)
    [optimize.weights]                 # instead of objective: maximise sum(weight * column)

Everything is checked before any compute starts; errors name the file, key and allowed values.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from pathlib import Path

from rcast_jax.chassis.variants import check_range, setter
from rcast_jax.core.errors import ConfigError
from rcast_jax.core.tomlcfg import read_toml
from rcast_jax.scenarios.arrays import ARRAY_SCENARIOS as SWEEP_SCENARIOS

SAMPLINGS = ("grid", "random", "lhs", "sobol")
OPTIMIZERS = ("adam", "sgd")
SCHEDULES = ("constant", "cosine")
# scenarios whose metrics carry gradients (rollouts on soft soil, static analyses); the dynamic step climb and
# the slope grid's largest angle are step functions of the design: they check optimised designs instead
DIFFERENTIABLE = ("flat_drive", "drawbar_pull", "tipover", "step_quasistatic")
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(<=|>=)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


@dataclasses.dataclass(frozen=True)
class OptimizeSpec:
    """The ``[optimize]`` table: maximise sum(weight * column) subject to ``column <= / >= bound``."""

    objective: tuple     # ((column, weight), ...)
    constraints: tuple   # ((column, "<=" | ">=", bound, scale), ...)
    starts: int
    steps: int
    optimizer: str
    learning_rate: float  # step size in units of each parameter's range
    schedule: str        # constant | cosine (decay to 0 over the steps)
    screen: int          # Sobol points evaluated (forward) to choose the starts; 0: the first valid points
    penalty: float       # augmented-Lagrangian penalty rho (constraints scaled by their bounds)
    keep: int            # best designs written (chassis TOML each)
    checks: tuple = ()   # further scenarios run on the final designs only (e.g. the dynamic step climb)
    check_params: dict = dataclasses.field(default_factory=dict)  # their [scenario.X] parameters

    def columns(self) -> tuple:
        return tuple(dict.fromkeys([c for c, _ in self.objective] + [c[0] for c in self.constraints]))

    def scenarios(self) -> tuple:
        return tuple(dict.fromkeys(c.split(".")[0] for c in self.columns() if "." in c))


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
    optimize: OptimizeSpec | None = None  # the [optimize] table (rcast optimize); not part of the sweep's hash

    def to_json(self) -> dict:
        """The sweep's identity (the [optimize] table excluded: a sweep ignores it)."""
        d = dataclasses.asdict(self)
        d.pop("source")
        d.pop("optimize")
        return d

    def optimize_json(self) -> dict:
        return {"sweep": self.to_json(), "optimize": dataclasses.asdict(self.optimize) if self.optimize else None}

    def optimize_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.optimize_json(), sort_keys=True).encode()).hexdigest()[:16]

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
    sparams, check_params = {}, {}
    opt_raw = t.raw("optimize", default=None)
    checks = opt_raw.get("checks", []) if isinstance(opt_raw, dict) else []
    for c in checks if isinstance(checks, list) else []:
        if c not in SWEEP_SCENARIOS:
            raise ConfigError(src, "optimize.checks", f"entry {c!r} is not a scenario", ", ".join(SWEEP_SCENARIOS))
    for sc in tuple(scenarios) + tuple(c for c in checks if c not in scenarios):
        sub = st.table(sc, required=False)
        raw = {k: sub.raw(k) for k in list(sub._data)}
        (sparams if sc in scenarios else check_params)[sc] = registry.get(sc).validate(
            raw, source=f"{src} [scenario.{sc}]")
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
    opt = _read_optimize(t.table("optimize", required=False), src, scenarios, check_params) if t.has("optimize") \
        else None
    t.finish()
    return SweepSpec(name=name, source=src, chassis=chassis, samples=samples, sampling=sampling, seed=seed,
                     shard_size=shard, soils=tuple(soils), scenarios=tuple(scenarios), parameters=tuple(params),
                     grid_levels=levels, scenario_params=sparams, objectives=tuple(objectives), optimize=opt)


def _check_column(src: str, key: str, col: str, scenarios) -> None:
    if col == "mass_kg":
        return
    sc = col.split(".")[0]
    if "." not in col or sc not in scenarios:
        raise ConfigError(src, key, f"column {col!r} is not 'mass_kg' or SCENARIO.METRIC of a scenario of this file",
                          f"mass_kg or a metric of {', '.join(scenarios)}")
    if sc not in DIFFERENTIABLE:
        raise ConfigError(src, key, f"column {col!r}: scenario '{sc}' is not differentiable (rigid impacts or a grid "
                          "of trials); it checks the optimised designs instead (the step objective is "
                          "step_quasistatic.mu_needed)", f"columns of {', '.join(DIFFERENTIABLE)}")


def _read_optimize(ot, src: str, scenarios, check_params: dict) -> OptimizeSpec:
    wt = ot.table("weights", required=False)
    weights = [(k, wt.number(k)) for k in list(wt._data)]
    wt.finish()
    if ot.has("objective") == bool(weights):
        raise ConfigError(src, "optimize.objective", "needs exactly one of objective = 'COLUMN:max|min' or an "
                          "[optimize.weights] table", "one of them")
    if ot.has("objective"):
        item = ot.string("objective")
        col, _, sense = item.rpartition(":")
        if sense not in ("max", "min") or not col:
            raise ConfigError(src, "optimize.objective", f"= {item!r} is not COLUMN:max or COLUMN:min",
                              "e.g. 'drawbar_pull.drawbar_pull_over_weight:max'")
        weights = [(col, 1.0 if sense == "max" else -1.0)]
    for col, _ in weights:
        _check_column(src, "optimize.objective" if ot.has("objective") else f"optimize.weights.{col}", col, scenarios)
    cons = []
    for item in ot.strings("constraints", default=()):
        m = _CONSTRAINT.match(item)
        if not m:
            raise ConfigError(src, "optimize.constraints", f"entry {item!r} is not 'COLUMN <= BOUND' or 'COLUMN >= BOUND'",
                              "e.g. 'tipover.tipover_min_deg >= 30'")
        col, op, bound = m.group(1), m.group(2), float(m.group(3))
        _check_column(src, "optimize.constraints", col, scenarios)
        cons.append((col, op, bound, abs(bound) if bound != 0.0 else 1.0))
    spec = OptimizeSpec(objective=tuple(weights), constraints=tuple(cons),
                        starts=ot.integer("starts", default=16, ge=1, le=100_000),
                        steps=ot.integer("steps", default=40, ge=1, le=100_000),
                        optimizer=ot.string("optimizer", default="adam", choices=OPTIMIZERS),
                        learning_rate=ot.number("learning_rate", default=0.05, gt=0.0, le=1.0),
                        schedule=ot.string("schedule", default="constant", choices=SCHEDULES),
                        screen=ot.integer("screen", default=0, ge=0, le=10_000_000),
                        penalty=ot.number("penalty", default=10.0, gt=0.0),
                        keep=ot.integer("keep", default=5, ge=1, le=1000),
                        checks=ot.strings("checks", default=(), choices=SWEEP_SCENARIOS), check_params=check_params)
    ot.finish()
    if spec.screen and spec.screen < spec.starts:
        raise ConfigError(src, "optimize.screen", f"= {spec.screen} is fewer than the {spec.starts} starts",
                          f"0 or >= starts = {spec.starts}")
    return spec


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
