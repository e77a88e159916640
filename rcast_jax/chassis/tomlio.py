"""Chassis configs written back to TOML: every config field under the key the family's reader takes, so
that the text read back (:func:`rcast_jax.chassis.chassis_from_dict` or any command's chassis argument)
gives the same config. Used for the designs a sweep ranking or an optimisation reports."""
from __future__ import annotations

import json
import math

# config field -> TOML key (dotted: table.key) per family; fields not listed are not written
_COMMON = {"name": "name", "gravity": "gravity", "track": "track", "body_mass": "body.mass",
           "body_com": "body.com", "body_size": "body.size", "wheel_radius": "wheels.radius",
           "wheel_width": "wheels.width", "wheel_mass": "wheels.mass", "grousers": "wheels.grousers",
           "grouser_height": "wheels.grouser_height", "joint_damping": "suspension.joint_damping",
           "wheel_armature": "suspension.wheel_armature", "link_thickness": "suspension.link_thickness",
           "lock": "suspension.lock"}
TOML_KEYS = {
    "rocker_bogie": {**_COMMON, "rocker_mass": "rocker.mass", "rocker_com": "rocker.com",
                     "rear_wheel": "rocker.rear_wheel", "bogie_pivot": "rocker.bogie_pivot",
                     "bogie_mass": "bogie.mass", "bogie_com": "bogie.com", "middle_wheel": "bogie.middle_wheel",
                     "front_wheel": "bogie.front_wheel",
                     "differential_stiffness": "suspension.differential_stiffness",
                     "differential_damping": "suspension.differential_damping"},
    "three_bogie": {**_COMMON, "side_pivot": "side_bogie.pivot", "side_mass": "side_bogie.mass",
                    "side_com": "side_bogie.com", "front_leg": "side_bogie.front_leg",
                    "middle_leg": "side_bogie.middle_leg", "rear_pivot": "rear_bogie.pivot",
                    "rear_mass": "rear_bogie.mass", "rear_com": "rear_bogie.com", "rear_leg": "rear_bogie.leg",
                    "leg_length": "legs.length", "leg_mass": "legs.mass", "walking_angle_deg": "legs.walking_angle_deg",
                    "knee_stiffness": "legs.knee_stiffness", "knee_damping": "legs.knee_damping",
                    "servo_kp": "suspension.servo_kp", "servo_kd": "suspension.servo_kd"},
}


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(data: dict, header: str = "") -> str:
    """TOML text of a dict of scalars, arrays and (nested) tables."""
    lines = [f"# {h}" for h in header.splitlines()] if header else []

    def table(d: dict, prefix: str):
        for k, v in d.items():
            if not isinstance(v, dict):
                lines.append(f"{k} = {toml_value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                lines.extend(["", f"[{prefix}{k}]"])
                table(v, f"{prefix}{k}.")

    table(data, "")
    return "\n".join(lines) + "\n"


def config_dict(cfg) -> dict:
    """The nested TOML data of a chassis config (every field its family reads)."""
    if cfg.family not in TOML_KEYS:
        raise ValueError(f"no TOML key map for chassis family {cfg.family!r}")
    data: dict = {"family": cfg.family}
    for field, key in TOML_KEYS[cfg.family].items():
        v = getattr(cfg, field)
        if isinstance(v, tuple):
            v = list(v)
        *path, leaf = key.split(".")
        d = data
        for p in path:
            d = d.setdefault(p, {})
        d[leaf] = v
    return data


def config_toml(cfg, header: str = "") -> str:
    """TOML text that reads back to ``cfg`` (SI units)."""
    return to_toml(config_dict(cfg), header)
