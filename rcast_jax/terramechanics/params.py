"""Soil and wheel parameters: frozen PyTrees (differentiable leaves, static topology) and their TOML files.

Soil TOML keys (SI, the names are a public interface):

    n [-]                     sinkage exponent (Bekker)
    k_c [N/m^(n+1)]           cohesive modulus of deformation (Bekker)
    k_phi [N/m^(n+2)]         frictional modulus of deformation (Bekker)
    cohesion [Pa]             Mohr-Coulomb cohesion c
    friction_angle_deg [deg]  Mohr-Coulomb internal friction angle phi, in (0, 90)
    shear_modulus [m]         Janosi-Hanamoto shear deformation modulus K
    theta_m_c1 [-]            peak-stress angle: theta_m = (c1 + c2 s) theta_f (Wong-Reece)
    theta_m_c2 [-]            used by the effect ``stress_peak_shift``
    theta_r_c3 [-]            rear angle theta_r = -c3 theta_f, used by the effect ``rear_region``
    density [kg/m^3]          bulk density rho
    gravity [m/s^2]           optional, default 9.81 (where the soil is loaded)
    source                    citation (string, required)
    name, description         optional strings
    [effects] table           optional parameters of the named effects (see ``effects.registry``)

Chrono SCM users: Chrono's Kphi [Pa/m^n] equals k_phi [N/m^(n+2)] here and Chrono's Kc [Pa/m^(n-1)]
equals k_c [N/m^(n+1)]; Wong's tables in kN units are multiplied by 1000.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax.numpy as jnp

from rcast_jax.core.errors import ConfigError
from rcast_jax.core.pytree import pytree_dataclass, static_field
from rcast_jax.core.tomlcfg import Table, read_toml, table_from_dict

# (key, lower bound, lower inclusive, upper bound, unit, doc)
SOIL_KEYS = (
    ("n", 0.0, False, 5.0, "-", "sinkage exponent"),
    ("k_c", 0.0, True, None, "N/m^(n+1)", "cohesive modulus"),
    ("k_phi", 0.0, True, None, "N/m^(n+2)", "frictional modulus"),
    ("cohesion", 0.0, True, None, "Pa", "cohesion"),
    ("friction_angle_deg", 0.0, False, 90.0, "deg", "internal friction angle"),
    ("shear_modulus", 0.0, False, None, "m", "shear deformation modulus K"),
    ("theta_m_c1", 0.0, True, 1.0, "-", "theta_m = (c1 + c2 s) theta_f"),
    ("theta_m_c2", 0.0, True, 1.0, "-", "slip shift of theta_m (effect stress_peak_shift)"),
    ("theta_r_c3", 0.0, True, 1.0, "-", "theta_r = -c3 theta_f (effect rear_region)"),
    ("density", 0.0, False, None, "kg/m^3", "bulk density"),
)
BASE_NAMES = tuple(k[0] for k in SOIL_KEYS)


@pytree_dataclass
class Soil:
    """Soil parameters (all leaves, SI units; see the module docstring for meanings).

    ``effect_params`` maps effect parameter names (e.g. ``slip_sinkage_n1``) to values; its keys are
    tree structure, its values leaves.
    """

    n: jnp.ndarray
    k_c: jnp.ndarray
    k_phi: jnp.ndarray
    cohesion: jnp.ndarray
    friction_angle_deg: jnp.ndarray
    shear_modulus: jnp.ndarray
    theta_m_c1: jnp.ndarray
    theta_m_c2: jnp.ndarray
    theta_r_c3: jnp.ndarray
    density: jnp.ndarray
    gravity: jnp.ndarray = 9.81
    effect_params: dict = dataclasses.field(default_factory=dict)
    name: str = static_field(default="soil")

    @property
    def friction_angle(self):
        """phi [rad]."""
        return jnp.deg2rad(self.friction_angle_deg)

    def get(self, key: str):
        """Any base or effect parameter by its public name."""
        if key in BASE_NAMES or key == "gravity":
            return getattr(self, key)
        if key in self.effect_params:
            return self.effect_params[key]
        raise KeyError(f"unknown soil parameter {key!r}; known: {', '.join(self.parameter_names())}")

    def set(self, **values) -> "Soil":
        """Copy with base and/or effect parameters replaced (differentiable)."""
        base = {k: v for k, v in values.items() if k in BASE_NAMES or k == "gravity"}
        eff = {k: v for k, v in values.items() if k not in base}
        unknown = [k for k in eff if k not in self.effect_params]
        if unknown:
            raise KeyError(f"unknown soil parameter(s) {unknown}; known: {', '.join(self.parameter_names())}")
        new_eff = dict(self.effect_params)
        new_eff.update(eff)
        return dataclasses.replace(self, **base, effect_params=new_eff)

    def parameter_names(self) -> tuple[str, ...]:
        return BASE_NAMES + tuple(self.effect_params)

    def as_dict(self) -> dict[str, float]:
        out = {k: float(getattr(self, k)) for k in BASE_NAMES}
        out["gravity"] = float(self.gravity)
        out.update({k: float(v) for k, v in self.effect_params.items()})
        return out


RIM_PROFILES = ("cylindrical", "semi_spherical")


@pytree_dataclass
class Wheel:
    """Rigid wheel geometry.

    Attributes:
      radius: rim radius r [m] (grouser roots).
      width: width b [m].
      grouser_count: number of grousers N_g [-] (a leaf, so treads batch; 0 = smooth).
      grouser_height: grouser height h_g [m].
      grouser_angle_deg: angle between the grouser and the axle [deg] (0 = straight, e.g. 30 = angled).
      semi_spherical: 1.0 for a semi-spherical (rounded, radius b/2) tread, 0.0 for a cylindrical rim
        (a leaf, so all five treads of a run batch into one compiled call).
    """

    radius: jnp.ndarray
    width: jnp.ndarray
    grouser_count: jnp.ndarray = 0.0
    grouser_height: jnp.ndarray = 0.0
    grouser_angle_deg: jnp.ndarray = 0.0
    semi_spherical: jnp.ndarray = 0.0

    @property
    def rim_profile(self) -> str:
        return "semi_spherical" if float(self.semi_spherical) > 0.5 else "cylindrical"


def make_wheel(radius, width, grouser_count=0, grouser_height=0.0, grouser_angle_deg=0.0,
               rim_profile="cylindrical", source="<command line>") -> Wheel:
    """Validated :class:`Wheel` (errors name the source and the offending key)."""
    checks = (("radius", radius, "> 0 [m]", radius > 0), ("width", width, "> 0 [m]", width > 0),
              ("grouser_count", grouser_count, ">= 0", grouser_count >= 0),
              ("grouser_height", grouser_height, ">= 0 and < radius [m]", 0 <= grouser_height < radius),
              ("grouser_angle_deg", grouser_angle_deg, "in (-90, 90) [deg]", -90 < grouser_angle_deg < 90))
    for key, val, allowed, ok in checks:
        if not (ok and math.isfinite(float(val))):
            raise ConfigError(source, key, f"= {val!r} is out of range", allowed)
    if rim_profile not in RIM_PROFILES:
        raise ConfigError(source, "rim_profile", f"= {rim_profile!r} is not allowed", " or ".join(RIM_PROFILES))
    f = lambda x: jnp.asarray(float(x))  # noqa: E731
    return Wheel(radius=f(radius), width=f(width), grouser_count=f(grouser_count), grouser_height=f(grouser_height),
                 grouser_angle_deg=f(grouser_angle_deg), semi_spherical=f(rim_profile == "semi_spherical"))


# ------------------------------------------------------------------------------------------ soil files
def soil_from_table(t: Table) -> Soil:
    """Read and validate a soil TOML table; unknown keys and out-of-range values are errors."""
    from rcast_jax.terramechanics.effects import registry

    vals = {}
    for key, lo, lo_incl, hi, unit, _doc in SOIL_KEYS:
        kw = {"ge" if lo_incl else "gt": lo}
        if hi is not None:
            kw["le" if key.startswith("theta") else "lt"] = hi
        vals[key] = t.number(key, unit=unit, **kw)
    gravity = t.number("gravity", default=9.81, gt=0.0, unit="m/s^2")
    t.string("source")
    name = t.string("name", default=Path(t.source).stem if t.source != "<built-in>" else "soil")
    t.string("description", default="")
    eff = t.table("effects", required=False)
    effect_params = {}
    for e in registry().values():
        for p in e.params:
            if p.soil_key:
                continue
            effect_params[p.name] = eff.number(p.name, default=p.default, ge=p.lo, le=p.hi, unit=p.unit)
    eff.finish()
    t.finish()
    a = lambda x: jnp.asarray(float(x))  # noqa: E731
    return Soil(**{k: a(v) for k, v in vals.items()}, gravity=a(gravity),
                effect_params={k: a(v) for k, v in effect_params.items()}, name=name)


def soil_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "configs" / "soils"


def soil_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in soil_dir().glob("*.toml")))


def load_soil(name_or_file: str | Path) -> Soil:
    """A soil from the library (``configs/soils/NAME.toml``) or from a TOML file."""
    p = Path(name_or_file)
    if p.suffix != ".toml" and not p.exists():
        cand = soil_dir() / f"{name_or_file}.toml"
        if not cand.exists():
            raise ConfigError(name_or_file, None, "is neither a soil file nor a library soil",
                              "a .toml path or one of " + ", ".join(soil_names()))
        p = cand
    return soil_from_table(read_toml(p))


def soil_source(name_or_file: str | Path) -> str:
    """The citation string of a soil file."""
    p = Path(name_or_file)
    if p.suffix != ".toml":
        p = soil_dir() / f"{name_or_file}.toml"
    import tomllib
    return tomllib.loads(p.read_text()).get("source", "")


def soil_from_dict(data: dict, source: str = "<built-in>") -> Soil:
    return soil_from_table(table_from_dict(data, source))


def with_overrides(soil: Soil, overrides: dict[str, float], source: str = "--set") -> Soil:
    """Soil with ``KEY=VALUE`` overrides applied and re-validated (for ``rcast testbed --set``)."""
    data = soil.as_dict()
    unknown = [k for k in overrides if k not in data]
    if unknown:
        raise ConfigError(source, unknown[0], "is not a soil key", ", ".join(sorted(data)))
    data.update(overrides)
    base = {k: data[k] for k in BASE_NAMES}
    effects = {k: v for k, v in data.items() if k not in BASE_NAMES and k != "gravity"}
    return soil_from_table(table_from_dict({**base, "gravity": data["gravity"], "source": source,
                                            "name": soil.name, "effects": effects}, source))
