"""Registry of chassis families: TOML loader, body table, wheel/joint naming, per family.

A new family is one new entry in ``_FAMILIES``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

from rcast_jax.core.errors import ConfigError
from rcast_jax.core.tomlcfg import Table, read_toml, table_from_dict


@dataclasses.dataclass(frozen=True)
class Family:
    name: str
    from_table: Callable
    body_table: Callable
    wheel_names: Callable
    differential_pairs: Callable
    joint_roles: Callable
    motor_joints: Callable
    flat_qpos: Callable
    quasistatic_config: Callable
    # array-built variants (rcast_jax.chassis.variants): sweepable fields with lower bounds, validity reasons,
    # and the array forms of the checks, the flat-ground pose, the wheelbase and the total mass
    sweepable: dict = dataclasses.field(default_factory=dict)
    reasons: tuple = ()
    array_checks: Callable | None = None
    flat_qpos_xp: Callable | None = None
    wheelbase_xp: Callable | None = None
    total_mass_xp: Callable | None = None
    doc: str = ""


def _rocker_bogie() -> Family:
    from rcast_jax.chassis import rocker_bogie as rb

    def roles(cfg):
        return {"suspension": ("rocker_left", "rocker_right", "bogie_left", "bogie_right"),
                "spin": tuple(f"spin_{w}" for w in rb.WHEEL_NAMES)}

    return Family(
        name=rb.FAMILY, from_table=rb.from_table, body_table=rb.body_table,
        wheel_names=lambda cfg: rb.WHEEL_NAMES, differential_pairs=rb.differential_pairs,
        joint_roles=roles, motor_joints=lambda cfg: tuple(f"spin_{w}" for w in rb.WHEEL_NAMES),
        flat_qpos=rb.flat_qpos, quasistatic_config=lambda cfg: cfg, sweepable=rb.SWEEPABLE, reasons=rb.REASONS,
        array_checks=rb.array_checks, flat_qpos_xp=rb.flat_qpos_xp, wheelbase_xp=rb.wheelbase_xp,
        total_mass_xp=rb.total_mass_xp, doc=rb.__doc__ or "",
    )


def _three_bogie() -> Family:
    from rcast_jax.chassis import three_bogie as tb

    return Family(
        name=tb.FAMILY, from_table=tb.from_table, body_table=tb.body_table, wheel_names=lambda cfg: tb.WHEEL_NAMES,
        differential_pairs=lambda cfg: (), joint_roles=tb.joint_roles, motor_joints=tb.motor_joints,
        flat_qpos=tb.flat_qpos, quasistatic_config=tb.quasistatic_config, sweepable=tb.SWEEPABLE, reasons=tb.REASONS,
        array_checks=tb.array_checks, flat_qpos_xp=tb.flat_qpos_xp, wheelbase_xp=tb.wheelbase_xp,
        total_mass_xp=tb.total_mass_xp, doc=tb.__doc__ or "")


_FAMILIES: dict[str, Callable[[], Family]] = {"rocker_bogie": _rocker_bogie, "three_bogie": _three_bogie}


def names() -> tuple[str, ...]:
    return tuple(_FAMILIES)


def family(name: str) -> Family:
    if name not in _FAMILIES:
        raise KeyError(f"unknown chassis family {name!r}; known: {', '.join(_FAMILIES)}")
    return _FAMILIES[name]()


def from_table(t: Table):
    fam_name = t.string("family", choices=list(_FAMILIES))
    t._used.discard("family")  # the family's own reader checks it again
    return family(fam_name).from_table(t)


def config_dir() -> Path:
    """The repository's ``configs/`` folder."""
    return Path(__file__).resolve().parents[2] / "configs"


def resolve_chassis_path(name_or_file: str | Path) -> Path:
    """A chassis TOML path, or a name in ``configs/chassis/`` (``rb_val`` -> configs/chassis/rb_val.toml)."""
    p = Path(name_or_file)
    if p.suffix == ".toml" or p.exists():
        return p
    cand = config_dir() / "chassis" / f"{name_or_file}.toml"
    if cand.exists():
        return cand
    known = sorted(q.stem for q in (config_dir() / "chassis").glob("*.toml"))
    raise ConfigError(name_or_file, None, "is neither a chassis file nor a known chassis name",
                      "a .toml path or one of " + ", ".join(known))


def load_chassis(name_or_file: str | Path = "rb_val"):
    """Load and validate a chassis config from TOML (file path or name under configs/chassis)."""
    return from_table(read_toml(resolve_chassis_path(name_or_file)))


def chassis_from_dict(data: dict, source: str = "<built-in>"):
    return from_table(table_from_dict(data, source))
